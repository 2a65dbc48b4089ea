"""Training-sample throughput: LfHCPDataset on a published v1 dataset against the public code's HDF5 loader.

    python benchmarks/loader.py [--sequences 4096] [--batches 60] [--repeats 3] [--workers 2]

Both sides serve the same items (5 scans in metres, 5 past and 5 future commands, the goal; 38 per
sequence) from the same synthetic sequences, through ``torch.utils.data.DataLoader`` with batch 256
and 2 workers, shuffled:

- ours: ``LfHCPDataset(...).dataloader()``: Zarr v3 shards, whole chunks decoded into a per-worker
  cache, ``ChunkShuffleSampler``, batched ``__getitems__``;
- public code (``LfD_2D/dataloader.py``, ``Single_Render_Dataset`` in autoregressive mode, with the
  HDF5 file of ``render_demo_2D_mpi.py``'s ``dataset_aggregator``): one ``LfH_demo.h5`` with float64
  datasets ``laser`` (N, 47, 720) m, ``goal`` (N, 47, 2), ``cmd`` (N, 47, 2), created from the first
  window and grown by ``resize`` one window at a time (h5py's automatic chunks, no compression);
  each item reads ``laser[traj, s+1:s+6]``, ``goal[traj, s+5]``, ``cmd[traj, s:s+10]`` with h5py
  from a file opened lazily per worker (``swmr=True``), then ``ToTensor``; ``shuffle=True``.

Prints samples/s (median over repeats, each timed from the first batch to the last, so worker start
is excluded) for both, and the ratio. Files are freshly written, so both read from the page cache.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its OpenMP runtime

import argparse
import statistics
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np
import torch
import zarr
from torch.utils.data import DataLoader, Dataset

from lfhcp_data.dataset.format import MM_PER_M
from lfhcp_data.dataset.publish import publish_run
from lfhcp_data.loader import LfHCPDataset
from lfhcp_data.store.code_identity import code_identity
from lfhcp_data.store.manifest import CodeRecord, StageManifest
from lfhcp_data.store.run import RunDir
from lfhcp_data.testing.synthetic_dataset import SyntheticSpec, write_synthetic

BATCH = 256
HISTORY = HORIZON = 5


class PublicCodeH5Dataset(Dataset):
    """The public code's access pattern: three h5py reads per item from one HDF5 file."""

    def __init__(self, path: Path):
        self.path = path
        with h5py.File(path, "r") as f:
            rows, steps = f["laser"].shape[:2]
        self.total_required = (
            HISTORY + (HORIZON - 1) + 1
        )  # sequence_length + future_cmd_pred + autoregressive
        self.l_sequences = steps - self.total_required + 1
        self.length = rows * self.l_sequences
        self.file: h5py.File | None = None

    def __len__(self) -> int:
        return self.length

    def read(self, idx: int) -> dict[str, np.ndarray]:
        """Item ``idx`` as the public code reads it (``dataloader.py:196-216``): goal (2,), laser (L, 720) m, cmd (L+N, 2)."""
        if self.file is None:
            self.file = h5py.File(self.path, "r", swmr=True)
        traj, seq = divmod(int(idx), self.l_sequences)
        return {
            "goal": self.file["goal"][traj, seq + HISTORY],
            "laser": self.file["laser"][traj, seq + 1 : seq + HISTORY + 1],
            "cmd": self.file["cmd"][traj, seq : seq + HISTORY + HORIZON],
        }

    def __getitem__(self, idx: int) -> dict[str, torch.Tensor]:
        return {
            k: torch.from_numpy(v.astype(np.float32)) for k, v in self.read(idx).items()
        }  # their ToTensor


def build(folder: Path, sequences: int) -> tuple[str, Path]:
    """Publish a synthetic dataset of ``sequences`` sequences and write the same data as the public HDF5."""
    spec = SyntheticSpec(windows=sequences // 2, samples_per_window=2, recordings=1, stride=4)
    store = RunDir(folder / "run")
    out = store.begin("render", "0" * 64)
    write_synthetic(out, spec)
    store.commit(
        StageManifest(
            stage="render",
            code=CodeRecord.of(code_identity("lfhcp_data.stages.render")),
            fingerprint="0" * 64,
            config={},
            inputs={},
            outputs=[],
            wall_time_s=0.0,
            package_version="bench",
            created_at=datetime.now(UTC),
        )
    )
    url = publish_run(store.root, str(folder / "published"), "1.0.0", command="benchmarks/loader.py").url

    group = zarr.open_group(f"{url}/dataset.zarr", mode="r")
    scans, goal, cmd = group["scans"][:], group["goal"][:], group["cmd"][:]
    h5 = folder / "LfH_demo.h5"
    with h5py.File(h5, "w") as f:
        sets = None
        for w in range(spec.windows):  # one pickle per window in the public code, appended in order
            rows = slice(2 * w, 2 * w + 2)
            demo = {
                "laser": scans[rows].astype(np.float64) / MM_PER_M,
                "goal": goal[rows].astype(np.float64),
                "cmd": cmd[rows].astype(np.float64),
            }
            if sets is None:
                sets = {
                    k: f.create_dataset(k, data=v, maxshape=(None, *v.shape[1:])) for k, v in demo.items()
                }
                continue
            for k, v in demo.items():
                sets[k].resize(sets[k].shape[0] + len(v), axis=0)
                sets[k][-len(v) :] = v
    return url, h5


def rate(loader: DataLoader, batches: int) -> float:
    """Samples/s from the first batch to the ``batches``-th."""
    it = iter(loader)
    first = next(it)
    start, n = time.perf_counter(), 0
    for _ in range(batches):
        batch = next(it)
        n += len(next(iter(batch.values())))
    elapsed = time.perf_counter() - start
    del first, it
    return n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sequences", type=int, default=4096)
    parser.add_argument("--batches", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        url, h5 = build(Path(tmp), args.sequences)
        ours_ds = LfHCPDataset(url, split="all", history=HISTORY, horizon=HORIZON)
        peer_ds = PublicCodeH5Dataset(h5)
        assert len(ours_ds) == len(peer_ds)
        zarr_mb = sum(p.stat().st_size for p in Path(url).rglob("*") if p.is_file()) / 1e6
        print(
            f"{args.sequences:,} sequences, {len(ours_ds):,} items; Zarr {zarr_mb:,.0f} MB, HDF5 {h5.stat().st_size / 1e6:,.0f} MB "
            f"(built in {time.perf_counter() - start:.0f} s)"
        )
        batches = min(args.batches, len(ours_ds) // BATCH - 2)
        ours, peer = [], []
        for repeat in range(args.repeats):
            ours.append(
                rate(ours_ds.dataloader(batch_size=BATCH, num_workers=args.workers, seed=repeat), batches)
            )
            generator = torch.Generator().manual_seed(repeat)
            peer.append(
                rate(
                    DataLoader(
                        peer_ds, batch_size=BATCH, shuffle=True, num_workers=args.workers, generator=generator
                    ),
                    batches,
                )
            )
    fmt = ", ".join
    print(
        f"LfHCPDataset (Zarr, chunk sampler)   median {statistics.median(ours):9,.0f} samples/s  (runs: {fmt(f'{r:,.0f}' for r in ours)})"
    )
    print(
        f"public code (HDF5 row by row, h5py)  median {statistics.median(peer):9,.0f} samples/s  (runs: {fmt(f'{r:,.0f}' for r in peer)})"
    )
    print(
        f"ratio {statistics.median(ours) / statistics.median(peer):.1f}x  (batch {BATCH}, {args.workers} workers, {batches} batches per run)"
    )


if __name__ == "__main__":
    main()
