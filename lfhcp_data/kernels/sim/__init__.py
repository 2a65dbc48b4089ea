"""The closed-loop simulator's numerical kernels (pure numpy, no I/O).

Modules: ``kinematics`` (differential drive on exact arcs, the Jackal's limits), ``footprint``
(exact gaps between the box footprint and circles or wall boxes), ``keyframes`` (obstacles moving
linearly in time through looping keyframes), ``lidar`` (the dataset's sensor through the render
kernel, plus exact ray-box walls), ``safety`` (the public deployment's rollout check against a scan).
The episode loop that ties them together lives in ``lfhcp_data.evaluate.episode``.
"""

from __future__ import annotations
