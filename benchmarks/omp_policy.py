"""A library user gets the CLI's speed: the decoder's 128 x 10 forward+backward under load, three ways.

Each way runs in a fresh interpreter (OpenMP reads ``OMP_WAIT_POLICY`` once, when torch loads), all
with torch's default thread count, while ``--load`` busy processes keep the cores busy:

- ``library``: a script that imports ``lfhcp_data`` and then uses the decoder (the package sets
  ``OMP_WAIT_POLICY=PASSIVE`` on import unless it is set);
- ``cli``: the environment the command line runs in (``OMP_WAIT_POLICY=PASSIVE`` given explicitly);
- ``spinning`` (the peer: what a library user got before): torch imported first, the variable unset,
  so idle OpenMP threads spin.

Prints the median step time of each and the ratios; library / cli should be about 1.

    python benchmarks/omp_policy.py [--load 2] [--repeats 30]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import time

SNIPPET = """
import json, sys, time
{imports}
from lfhcp_data.kernels.decoder.decode import solve
from lfhcp_data.testing.decoder_problems import random_problems
problem = random_problems(128, 10, "soft", seed=0, dtype=torch.float32)
inputs = [t.clone().requires_grad_(True) for t in problem]
times = []
for _ in range({repeats} + 3):
    start = time.perf_counter()
    out = solve(*inputs)
    (out.positions.square().sum() + out.velocities.square().sum()).backward()
    times.append(time.perf_counter() - start)
print(json.dumps({{"threads": torch.get_num_threads(), "times": times[3:]}}))
"""
WAYS = {
    "library": ("import lfhcp_data\nimport torch", {}),
    "cli": ("import lfhcp_data\nimport torch", {"OMP_WAIT_POLICY": "PASSIVE"}),
    "spinning": ("import torch\nimport lfhcp_data", {}),
}


def busy(stop_at: float) -> None:
    """Keep one core busy until ``stop_at`` (time.time())."""
    x = 0
    while time.time() < stop_at:
        x += 1


def run(way: str, repeats: int) -> dict:
    imports, extra = WAYS[way]
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "OMP_NUM_THREADS")}
    env.update(extra)
    code = SNIPPET.format(imports=imports, repeats=repeats)
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--load", type=int, default=2, help="busy processes running beside the measurement")
    parser.add_argument("--repeats", type=int, default=30, help="timed forward+backward passes per way")
    args = parser.parse_args()
    stop_at = time.time() + 3600
    loaders = [mp.Process(target=busy, args=(stop_at,), daemon=True) for _ in range(args.load)]
    for p in loaders:
        p.start()
    try:
        medians = {}
        for way in ("library", "cli", "spinning"):  # each in a fresh interpreter, one after the other
            result = run(way, args.repeats)
            medians[way] = statistics.median(result["times"]) * 1e3
            print(
                f"{way:9s} {medians[way]:8.1f} ms median over {args.repeats} passes ({result['threads']} torch threads, load {args.load})"
            )
    finally:
        for p in loaders:
            p.terminate()
    print(
        f"library / cli = {medians['library'] / medians['cli']:.2f}x; spinning / library = {medians['spinning'] / medians['library']:.2f}x"
    )


if __name__ == "__main__":
    main()
