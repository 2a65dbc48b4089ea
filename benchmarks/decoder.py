"""Benchmark the decoder d against the public code's cvxpylayers formulation, in one process.

For one-hot and soft presence it builds a random batch (by default B = 128 samples, N = 10
obstacles, ``lfhcp_data.testing.decoder_problems``), runs forward + backward of a training-like
loss (squared error of the decoded plan's positions and velocities against a target plan, gradients
to the obstacle centres and presence), and prints per-sample times of both, their ratio, and the
largest control-point difference. The cvxpylayers side (SCS with the public code's ``max_iters``)
is timed on the first ``--peer-samples`` samples and scaled per sample. Times are medians over
``--repeats`` runs (``--peer-repeats`` for the peer); "cpu ms" is the process time of ours, which
a busy machine inflates less than the wall time. The last column compares the same samples
with the oracle settings of the tests (Clarabel at 1e-12, untimed). Where ours agrees with the
oracle, "max |dQ| m", the gap to the timed peer, is how far SCS at its default tolerance, as the
public code runs it, is from the exact minimiser.

    python benchmarks/decoder.py [--batch 128] [--obstacles 10] [--threads 2]

OpenMP's idle workers spin by default; on a small machine shared with other jobs a spinning
worker takes the core the main thread needs and every torch call waits on it, which can slow this
benchmark down many times over (seen in development; this script does not time it). The script
therefore sets ``OMP_WAIT_POLICY=PASSIVE`` unless the environment already chooses, and prints the
load average it ran under.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch starts its OpenMP runtime

import argparse
import statistics
import time

import torch

from lfhcp_data.kernels.bspline import basis_matrices
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.testing.decoder_problems import DecoderProblem, random_problems


def _target(batch: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A target plan: positions and velocities (batch, 233, 2)."""
    gen = torch.Generator().manual_seed(seed)
    return (
        0.3 * torch.randn(batch, 233, 2, generator=gen, dtype=torch.float64),
        0.3 * torch.randn(batch, 233, 2, generator=gen, dtype=torch.float64),
    )


def _plan_loss(
    positions: torch.Tensor, velocities: torch.Tensor, target: tuple[torch.Tensor, torch.Tensor]
) -> torch.Tensor:
    return ((positions - target[0]) ** 2).mean() + ((velocities - target[1]) ** 2).mean()


def _ours(
    problem: DecoderProblem, target: tuple[torch.Tensor, torch.Tensor]
) -> tuple[float, float, torch.Tensor, int]:
    """One forward + backward of our decoder: wall and CPU seconds, control points (B, 34, 2), fallbacks."""
    centres = problem.obstacle_centres.clone().requires_grad_(True)
    presence = problem.presence.clone().requires_grad_(True)
    start, start_cpu = time.perf_counter(), time.process_time()
    result = solve(problem.reference_pts, centres, problem.obstacle_radii, presence)
    _plan_loss(result.positions, result.velocities, target).backward()
    return (
        time.perf_counter() - start,
        time.process_time() - start_cpu,
        result.control_points.detach(),
        result.fallbacks,
    )


def _peer(
    layer, problem: DecoderProblem, target: tuple[torch.Tensor, torch.Tensor]
) -> tuple[float, torch.Tensor]:
    """One forward + backward of the cvxpylayers formulation: seconds, control points (b, 34, 2)."""
    basis = basis_matrices()
    position = torch.as_tensor(basis.position.copy())
    velocity = torch.as_tensor(basis.velocity.copy())
    centres = problem.obstacle_centres.clone().requires_grad_(True)
    presence = problem.presence.clone().requires_grad_(True)
    start = time.perf_counter()
    control = layer(problem.reference_pts, centres, problem.obstacle_radii, presence)
    _plan_loss(position @ control, velocity @ control, target).backward()
    return time.perf_counter() - start, control.detach()


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--batch", type=int, default=128, help="samples per batch (default 128)")
    parser.add_argument("--obstacles", type=int, default=10, help="obstacles per sample (default 10)")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--repeats", type=int, default=30, help="timed runs of our decoder (default 30)")
    parser.add_argument("--peer-samples", type=int, default=16, help="samples the peer solves (default 16)")
    parser.add_argument("--peer-repeats", type=int, default=3, help="timed runs of the peer (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random batch (default 0)")
    parser.add_argument("--skip-peer", action="store_true", help="time our decoder only")
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    layer = oracle = None
    if not args.skip_peer:
        from lfhcp_data.testing.peers.cvxpy_decoder import PUBLIC_CODE_SOLVER_ARGS, CvxpyDecoder

        layer = CvxpyDecoder(args.obstacles, solver_args=PUBLIC_CODE_SOLVER_ARGS)
        oracle = CvxpyDecoder(args.obstacles)

    print(
        f"decoder forward+backward: B = {args.batch}, N = {args.obstacles}, float64, "
        f"{torch.get_num_threads()} threads, OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}, "
        f"load average {os.getloadavg()[0]:.1f}; medians of {args.repeats} runs (peer: {args.peer_samples} samples, "
        f"{args.peer_repeats} runs, SCS with the public code's max_iters)"
    )
    header = (
        f"{'presence':<9} {'ours/batch ms':>13} {'(cpu ms)':>9} {'ours/sample ms':>14} {'peer/sample ms':>14} "
        f"{'ratio':>8} {'max |dQ| m':>10} {'fallbacks':>9} {'vs oracle m':>11}"
    )
    print(header)
    for offset, presence in enumerate(("one_hot", "soft")):
        problem = random_problems(args.batch, args.obstacles, presence, seed=args.seed + offset)
        target = _target(args.batch, args.seed + offset)
        for _ in range(3):
            _ours(problem, target)
        runs = [_ours(problem, target) for _ in range(args.repeats)]
        ours_batch = statistics.median(r[0] for r in runs)
        ours_cpu = statistics.median(r[1] for r in runs)
        ours_sample = ours_batch / args.batch
        control, fallbacks = runs[-1][2], runs[-1][3]
        ours = f"{presence:<9} {ours_batch * 1e3:13.2f} {ours_cpu * 1e3:9.2f} {ours_sample * 1e3:14.4f}"
        if layer is None or oracle is None:
            print(f"{ours} {'-':>14} {'-':>8} {'-':>10} {fallbacks:9d}")
            continue
        n = min(args.peer_samples, args.batch)
        head = DecoderProblem(*(t[:n] for t in problem))
        head_target = (target[0][:n], target[1][:n])
        peer_runs = [_peer(layer, head, head_target) for _ in range(args.peer_repeats)]
        peer_sample = statistics.median(r[0] for r in peer_runs) / n
        gap = float((control[:n] - peer_runs[-1][1]).abs().max())
        with torch.no_grad():
            exact = oracle(*head)
        oracle_gap = float((control[:n] - exact).abs().max())
        print(
            f"{ours} {peer_sample * 1e3:14.1f} {peer_sample / ours_sample:7.0f}x {gap:10.1e} {fallbacks:9d} "
            f"{oracle_gap:11.1e}"
        )


if __name__ == "__main__":
    main()
