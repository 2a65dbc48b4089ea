"""The viewer's JSON API over one published dataset: a summary, a paged sequence search, one sequence.

Only ``samples.parquet`` (one small row per sequence) is held in memory, for the search; a
sequence's arrays are read on request, one Zarr chunk at a time (the last chunk is kept, so
stepping through neighbouring sequences decodes it once). Nothing here loads the whole dataset.
"""

from __future__ import annotations

import re
import threading
from typing import Any

import numpy as np

from lfhcp_data.dataset.format import ARRAYS, BEAMS, MAX_RANGE_MM, OBSTACLE_KINDS, SEQUENCE_KINDS, STEPS
from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.export.order import EXPORT_SPLITS, export_order
from lfhcp_data.export.reader import ChunkReader
from lfhcp_data.view.scene import coverage_cells, critical_points

PAGE_LIMIT = 200  # most rows one /api/sequences page returns
FOOTPRINT_M = (
    0.508,
    0.430,
)  # Jackal length, width: the public code's visualization/iros25.ipynb ("Jackal dimensions (m)")
FIELD_OF_VIEW_DEG = (-135.0, 135.0)
SCAN_DT_S = 0.1
LIST_COLUMNS = ("sequence_id", "window_id", "sample_id", "kind", "n_critical", "n_random")
COUNT_DIGITS = 12  # a sequence id, window id, offset or limit in a request: far above any dataset
COUNT = re.compile(f"[0-9]{{1,{COUNT_DIGITS}}}")


class ViewerData:
    """One published dataset as the viewer reads it (see the module docstring)."""

    def __init__(self, url: str, storage_options: dict[str, Any] | None = None):
        self.dataset = open_dataset(url, storage_options)
        table = self.dataset.samples()
        self.samples = {
            name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names
        }
        self.n = table.num_rows
        order = export_order(self.dataset)
        self.split = np.empty(self.n, dtype=np.int8)
        for s, name in enumerate(EXPORT_SPLITS):
            a, b = order.bounds[name]
            self.split[order.sequences[a:b]] = s
        self._reader = ChunkReader(self.dataset, tuple(spec.name for spec in ARRAYS))
        self._lock = threading.Lock()

    def info(self) -> dict[str, Any]:
        """The dataset's identity and counts, and the geometry every sequence shares."""
        info = self.dataset.info
        return {
            "version": info.version,
            "fingerprint": info.fingerprint,
            "format": info.format,
            "licence": info.licence,
            "counts": info.counts.model_dump(),
            "k_slots": info.k_slots,
            "dcs": info.dcs.dcs if info.dcs else None,
            "kinds": list(SEQUENCE_KINDS),
            "splits": list(EXPORT_SPLITS),
            "steps": STEPS,
            "beams": BEAMS,
            "max_range_mm": MAX_RANGE_MM,
            "field_of_view_deg": list(FIELD_OF_VIEW_DEG),
            "scan_dt_s": SCAN_DT_S,
            "footprint_m": {"length": FOOTPRINT_M[0], "width": FOOTPRINT_M[1]},
        }

    def sequences(self, query: dict[str, str]) -> dict[str, Any]:
        """One page of sequences matching ``query``: ``id``, ``window``, ``kind``, ``split`` (all optional), ``offset``, ``limit``."""
        mask = np.ones(self.n, dtype=bool)
        if query.get("id"):
            mask &= self.samples["sequence_id"] == _integer(query, "id")
        if query.get("window"):
            mask &= self.samples["window_id"] == _integer(query, "window")
        if query.get("kind"):
            if query["kind"] not in SEQUENCE_KINDS:
                raise InputError(
                    "/api/sequences",
                    "kind",
                    f"{shown(query['kind'])} is not a sequence kind",
                    f"use one of {', '.join(SEQUENCE_KINDS)}",
                )
            mask &= self.samples["kind"] == query["kind"]
        if query.get("split"):
            if query["split"] not in EXPORT_SPLITS:
                raise InputError(
                    "/api/sequences",
                    "split",
                    f"{shown(query['split'])} is not a split",
                    f"use one of {', '.join(EXPORT_SPLITS)}",
                )
            mask &= self.split == EXPORT_SPLITS.index(query["split"])
        offset = _integer(query, "offset", 0)
        limit = min(PAGE_LIMIT, max(1, _integer(query, "limit", 50)))
        matches = np.flatnonzero(mask)
        page = matches[offset : offset + limit]
        rows = [
            {**{c: _plain(self.samples[c][i]) for c in LIST_COLUMNS}, "split": EXPORT_SPLITS[self.split[i]]}
            for i in page
        ]
        return {"total": len(matches), "offset": offset, "limit": limit, "rows": rows}

    def sequence(self, sequence_id: int) -> dict[str, Any]:
        """Everything the page draws of one sequence (arrays as nested lists; scans in mm)."""
        if not 0 <= sequence_id < self.n:
            raise InputError(
                "/api/sequence",
                "id",
                f"{sequence_id} is not a sequence (0 .. {self.n - 1})",
                "pick one from /api/sequences",
            )
        with self._lock:
            rows = {name: array[0] for name, array in self._reader.rows(np.array([sequence_id])).items()}
        pose, kind = rows["pose"], rows["obstacle_kind"]
        present = np.flatnonzero(kind != 0)
        obstacles = [
            {
                "slot": int(k),
                "kind": OBSTACLE_KINDS[int(kind[k])],
                "radius": float(rows["obstacle_radius"][k]),
                "track": rows["obstacles"][k].round(4).tolist(),
                "velocity": rows["obstacle_velocity"][k].round(4).tolist(),
            }
            for k in present
        ]
        meta = {c: _plain(self.samples[c][sequence_id]) for c in self.samples}
        return {
            **meta,
            "split": EXPORT_SPLITS[self.split[sequence_id]],
            "scans_mm": rows["scans"].tolist(),
            "pose": pose.round(5).tolist(),
            "cmd": rows["cmd"].round(5).tolist(),
            "goal": rows["goal"].round(5).tolist(),
            "obstacles": obstacles,
            "critical_points": critical_points(pose, rows["obstacles"], rows["obstacle_radius"], kind),
            "coverage": coverage_cells(
                pose, rows["obstacles"], rows["obstacle_velocity"], rows["obstacle_radius"], kind
            ),
        }


def _integer(query: dict[str, str], key: str, default: int | None = None) -> int:
    """An integer query parameter (``default`` when absent or empty), or an InputError naming it."""
    text = query.get(key)
    if text in (None, "") and default is not None:
        return default
    return parse_count(str(text), "/api/sequences", key)


def parse_count(text: str, file: str, field: str) -> int:
    """``text`` as a count: 1 to ``COUNT_DIGITS`` ASCII digits, nothing else.

    Strict because ``str.isdigit()`` also takes ``'²'`` (which ``int()`` refuses), ``int()`` takes
    other scripts' digits, signs, spaces and underscores, and refuses more than 4,300 digits.
    """
    if COUNT.fullmatch(text) is None:
        raise InputError(
            file,
            field,
            f"{shown(text)} is not a whole number of 1 to {COUNT_DIGITS} digits 0-9",
            f"give {field} as plain digits",
        )
    return int(text)


def shown(text: str, limit: int = 40) -> str:
    """``text`` quoted for a message, cut after ``limit`` characters (what a client sends can be long)."""
    return repr(text) if len(text) <= limit else f"{text[:limit]!r}... ({len(text):,} characters)"


def _plain(value: Any) -> Any:
    """A numpy scalar as a JSON-able Python value."""
    return value.item() if isinstance(value, np.generic) else value
