"""How fast the command line answers: ``lfhcp-data --help`` and ``status --help`` in fresh interpreters.

Ours is the lazy root (``lfhcp_data.cli.COMMANDS``: the root's help imports no command module). The
peer is the eager CLI it replaced, reproduced in the same interpreter: every command module
imported before the help is printed (what ``add_typer`` of every group did). Each way runs
``--repeats`` times as a fresh process; prints the median wall time of each and the ratio, and
which heavy libraries each one loaded.

    python benchmarks/cli_startup.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

WAYS = {
    "lazy --help": "from lfhcp_data.cli import main; sys.argv = ['lfhcp-data', '--help']; main()",
    "eager --help (peer)": (
        "from lfhcp_data.cli import COMMANDS, load_command, main\n"
        "for name in COMMANDS: load_command(name)\n"
        "sys.argv = ['lfhcp-data', '--help']; main()"
    ),
    "lazy status --help": "from lfhcp_data.cli import main; sys.argv = ['lfhcp-data', 'status', '--help']; main()",
}
PROBE = "\nimport sys\nprint(','.join(m for m in ('torch', 'zarr', 'matplotlib', 'scipy', 'numpy') if m in sys.modules), file=sys.stderr)"


def run(code: str) -> tuple[float, str]:
    """Wall seconds of one fresh interpreter running ``code`` (help output discarded), and the heavy modules it loaded."""
    program = f"import sys, atexit\natexit.register(lambda: exec({PROBE!r}))\n{code}"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", program], check=False, capture_output=True, text=True
    )  # help exits 0; the probe prints either way
    return time.perf_counter() - start, done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    medians = {}
    for name, code in WAYS.items():
        times, loaded = [], ""
        for _ in range(args.repeats):
            seconds, loaded = run(code)
            times.append(seconds)
        medians[name] = statistics.median(times)
        print(
            f"{name:22s} median {medians[name]:.3f} s over {args.repeats} (min {min(times):.3f} s); loaded: {loaded or 'none of them'}"
        )
    print(f"eager / lazy --help: {medians['eager --help (peer)'] / medians['lazy --help']:.1f}x")


if __name__ == "__main__":
    main()
