"""Planner training throughput: our loop on LfHCPDataset against the public code's loop on its HDF5 file.

    python benchmarks/train_planner.py [--sequences 2048] [--steps 12] [--warmup 2] [--repeats 3]
                                       [--threads 2] [--workers 1] [--peer-workers 2] [--batch 512]

Both loops train the same MotionPlannerTransformer (the paper's sizes, L = N = 5) with Adam and
gradient clipping at batch 512 on the same synthetic sequences (``benchmarks/loader.py``'s
``build``: one published v1 dataset, and the same data as the public ``LfH_demo.h5``), in one
process, alternating:

- ours: ``lfhcp_data.planner.training``'s batches (``LfHCPDataset`` caching the sliding shuffle's
  chunks, ``--workers`` DataLoader workers), augmentation batched in torch, targets by ``unfold``;
- public code: ``LfD_2D/dataloader.py``'s ``Single_Render_Dataset`` access pattern (three h5py
  reads per item, ``Flip``, ``Clip``, ``Noise``, ``ToTensor`` per item in numpy, default collation,
  ``shuffle=True``, ``--peer-workers`` workers) and ``LfD_main.py:144-197``'s step (targets stacked
  per position), on the same model.

A third line runs the public loop with the public module's forward (autograd through the full
Conv/ReLU/MaxPool activations, ``models.py:166-170``) instead of our scan encoder, to show what the
encoder saves. Prints, per loop, the median over repeats of samples/s (each repeat: ``--steps``
steps after ``--warmup``), the median share of step time spent waiting for the next batch, and the
ratios.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import torch
from loader import (  # benchmarks/loader.py: the public HDF5 reads, and the same sequences as a v1 dataset and that HDF5
    PublicCodeH5Dataset,
    build,
)
from torch.utils.data import DataLoader

import lfhcp_data  # noqa: F401  (first: it sets OMP_WAIT_POLICY before torch loads)
from lfhcp_data.config.planner import PlannerConfig
from lfhcp_data.planner.batches import PlannerBatch, augmented
from lfhcp_data.planner.evaluation import planner_loss
from lfhcp_data.planner.mixing import CACHE_MARGIN, start_cursors, training_loader
from lfhcp_data.planner.model import MotionPlannerTransformer
from lfhcp_data.planner.sources import batch_counts, open_sources

HISTORY = HORIZON = 5


class PublicRenderDataset(PublicCodeH5Dataset):
    """``Single_Render_Dataset`` (autoregressive, num_pred_cmd N): the public reads with the training transforms."""

    def __init__(self, path: Path, max_range: float = 5.0, noise: float = 0.03):
        super().__init__(path)
        self.max_range, self.noise = max_range, noise

    def __getitem__(self, idx: int) -> dict[str, torch.Tensor]:
        data = self.read(idx)
        if np.random.rand() > 0.5:  # Flip, dataloader.py:238-251
            data["laser"] = np.flip(data["laser"], axis=1)
            data["cmd"][:, 1] *= -1
            data["goal"][1] *= -1
        data["laser"] = np.minimum(data["laser"], self.max_range)  # Clip
        data["laser"] += np.random.normal(0, self.noise, size=data["laser"].shape)  # Noise
        return {k: torch.from_numpy(v.astype(np.float32)) for k, v in data.items()}  # ToTensor


class PublicForwardModel(MotionPlannerTransformer):
    """The same network with the public forward's scan encoder: autograd through ``lidar_cnn``."""

    def forward(self, scans: torch.Tensor, past_actions: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        b, t, beams = scans.shape
        x = self.lidar_cnn(scans.reshape(b * t, 1, beams)).squeeze(-1)
        x = self.lidar_norm(self.lidar_proj(x).view(b, t, self.embed_dim))
        x = self.pos_encoder(x + self.cmd_projection(past_actions))
        mask = torch.triu(torch.ones(t, t, dtype=torch.bool), diagonal=1)
        x = self.transformer(x, mask=mask)
        combined = torch.cat([x, self.goal_mlp(goal).unsqueeze(1).expand(-1, t, -1)], dim=-1)
        return self.action_head(combined).view(b, t, self.horizon, 2)


Step = Callable[[object], int]  # trains on one loader batch, returns its items


def ours_step(
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    config: PlannerConfig,
    generator: torch.Generator,
) -> Step:
    def step(raw: object) -> int:
        batch = augmented(PlannerBatch.from_loader(raw), config, generator)  # type: ignore[arg-type]
        loss = planner_loss(model(batch.scans, batch.past_actions, batch.goal), batch.targets())
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip_norm)
        optimizer.step()
        return len(batch)

    return step


def public_step(model: torch.nn.Module, optimizer: torch.optim.Optimizer) -> Step:
    def step(sample: object) -> int:  # LfD_main.py:148-189
        laser, goal, cmd = sample["laser"], sample["goal"].reshape(-1, 1, 2), sample["cmd"]  # type: ignore[index]
        optimizer.zero_grad()
        t_in = cmd.shape[1] - HORIZON
        logits = model(laser[:, :t_in], cmd[:, :t_in], goal.squeeze(1))
        target = torch.stack([cmd[:, t + 1 : t + 1 + HORIZON] for t in range(t_in)], dim=1)
        loss = torch.mean(torch.sum((logits - target) ** 2, dim=-1))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        return len(cmd)

    return step


def measure(batches: Iterator[object], step: Step, warmup: int, steps: int) -> tuple[float, float]:
    """(samples/s, share of step time waiting for batches) over ``steps`` steps after ``warmup``."""
    for _ in range(warmup):
        step(next(batches))
    wait = busy = 0.0
    items = 0
    for _ in range(steps):
        begin = time.perf_counter()
        raw = next(batches)
        ready = time.perf_counter()
        items += step(raw)
        end = time.perf_counter()
        wait, busy = wait + ready - begin, busy + end - begin
    return items / busy, wait / busy


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--sequences", type=int, default=2048)
    parser.add_argument("--steps", type=int, default=12)
    parser.add_argument("--warmup", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--workers", type=int, default=1, help="our loader workers")
    parser.add_argument("--peer-workers", type=int, default=2, help="the public loop's DataLoader workers")
    parser.add_argument("--batch", type=int, default=512)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    config = PlannerConfig(batch_size=args.batch, loader_workers=args.workers, steps=10**6)
    results: dict[str, list[tuple[float, float]]] = {"ours": [], "public": [], "public, public forward": []}
    with tempfile.TemporaryDirectory() as tmp:
        url, h5 = build(Path(tmp), args.sequences)
        sources = open_sources([url], "all", config, cache_chunks=config.shuffle_chunks + CACHE_MARGIN)
        peer_data = PublicRenderDataset(h5)
        print(
            f"{args.sequences:,} sequences, {sources.items:,} items; batch {args.batch}, {args.threads} torch threads, "
            f"{args.workers} / {args.peer_workers} loader workers (ours / public)"
        )
        needed = args.warmup + args.steps
        for repeat in range(args.repeats):
            for name, runs in results.items():
                torch.manual_seed(repeat)
                model = (
                    PublicForwardModel if name == "public, public forward" else MotionPlannerTransformer
                )(config).train()
                optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
                if name == "ours":
                    loader = training_loader(
                        sources,
                        batch_counts(sources, args.batch),
                        repeat,
                        config.shuffle_chunks,
                        start_cursors(1),
                        0,
                        needed,
                        args.workers,
                    )
                    step = ours_step(model, optimizer, config, torch.Generator().manual_seed(repeat))
                else:
                    loader = DataLoader(
                        peer_data,
                        batch_size=args.batch,
                        shuffle=True,
                        num_workers=args.peer_workers,
                        generator=torch.Generator().manual_seed(repeat),
                    )
                    step = public_step(model, optimizer)
                runs.append(measure(iter(loader), step, args.warmup, args.steps))
                print(
                    f"  repeat {repeat}: {name:24s} {runs[-1][0]:7.1f} samples/s, waiting {100 * runs[-1][1]:5.1f} %"
                )
    median = {
        name: (statistics.median(r for r, _ in runs), statistics.median(w for _, w in runs))
        for name, runs in results.items()
    }
    for name, (rate, wait) in median.items():
        print(
            f"{name:26s} median {rate:7.1f} samples/s ({args.batch / rate:5.2f} s/step), waiting for data {100 * wait:5.1f} % of step time"
        )
    print(
        f"ratio ours / public loop, same model: {median['ours'][0] / median['public'][0]:.2f}x; "
        f"ours / public loop with the public forward: {median['ours'][0] / median['public, public forward'][0]:.2f}x"
    )


if __name__ == "__main__":
    main()
