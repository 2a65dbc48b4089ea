"""The tables the ``sample`` stage writes and ``render`` reads: sequences, obstacle motion laws, window outcomes.

A module of their own, so that a change to how ``sample`` draws trajectories does not change
``render``'s code identity: render depends on the tables' shape, not on the sampler.
"""

from __future__ import annotations

import pyarrow as pa

#: An obstacle's motion law, in ``obstacles.parquet``'s column order: position (x, y) m at time t0 s,
#: velocity (vx, vy) m/s, acceleration (ax, ay) m/s^2, jerk (jx, jy) m/s^3, radius m.
MOTION_FIELDS = ("x", "y", "t0", "vx", "vy", "ax", "ay", "jx", "jy", "radius")

#: ``sequences.parquet``: one row per candidate sequence (a window's sample, or its open-space sequence).
SEQUENCES_SCHEMA = pa.schema(
    [
        pa.field("candidate_id", pa.int64(), nullable=False),
        pa.field("window_id", pa.int64(), nullable=False),
        pa.field("sample_id", pa.int32(), nullable=False),
        pa.field(
            "draw",
            pa.int32(),
            nullable=False,
            metadata={
                "description": "the draw behind the sample: its generator is SeedSequence(seed, (window_id, draw)); sample_id unless sample.selection = coverage"
            },
        ),
        pa.field("kind", pa.string(), nullable=False),
        pa.field("n_critical", pa.int16(), nullable=False),
        pa.field("n_random", pa.int16(), nullable=False),
    ]
)
#: ``obstacles.parquet``: one row per obstacle of a candidate, in slot order, with its kind (1 critical, 2 random).
OBSTACLES_SCHEMA = pa.schema(
    [
        pa.field("candidate_id", pa.int64(), nullable=False),
        pa.field("slot", pa.int16(), nullable=False),
        pa.field("kind", pa.int8(), nullable=False),
    ]
    + [pa.field(name, pa.float64(), nullable=False) for name in MOTION_FIELDS]
)
#: ``windows.parquet``: what became of every window the filter evaluated (sequences made, or why none).
OUTCOMES_SCHEMA = pa.schema(
    [
        pa.field("window_id", pa.int64(), nullable=False),
        pa.field("critical_sequences", pa.int32(), nullable=False),
        pa.field("open_space_sequences", pa.int32(), nullable=False),
        pa.field("reason", pa.string(), nullable=True),
    ]
)
