"""The LiDAR of dataset format v1 (docs/method.md section 7): 720 beams from -135 to +135 degrees, 5 m range.

Constants only, so modules that need the sensor's geometry (screening, goals, the simulator) do not
depend on the ray caster's code.
"""

from __future__ import annotations

N_BEAMS = 720  # beams per scan, both ends of the field of view included
FOV_DEG = 270.0  # field of view, centred on the sensor's yaw
MAX_RANGE = 5.0  # m; a beam that hits nothing within it reads this
