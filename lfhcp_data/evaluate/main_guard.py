"""Why a pool of workers died at start: the calling script has no ``if __name__ == "__main__":`` guard.

Worker processes are started with ``spawn`` (:class:`lfhcp_data.executors.local.LocalExecutor`),
which imports the main script again in every worker. A script that calls ``evaluate`` at its top
level therefore calls it again in each worker, whose attempt to start workers of its own is
refused by multiprocessing; the worker dies and the driver sees only ``BrokenProcessPool``.
:func:`check_main_guard` turns that into one line saying what to do.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

from lfhcp_data.errors import InputError


def unguarded_main() -> str | None:
    """The path of the main script when spawned workers re-run it and it has no top-level
    ``if __name__ == "__main__":`` block; None for a guarded script, the CLI, ``python -c`` or an
    interactive session (which workers do not re-run), or a script that cannot be read."""
    path = getattr(sys.modules.get("__main__"), "__file__", None)
    if not path:
        return None
    try:
        tree = ast.parse(Path(path).read_bytes())
    except (OSError, SyntaxError, ValueError):
        return None
    return None if any(_is_main_test(node) for node in tree.body) else str(path)


def _is_main_test(node: ast.stmt) -> bool:
    """``if __name__ == "__main__":`` (either side of the ``==``)."""
    if not (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)):
        return False
    test = node.test
    if len(test.ops) != 1 or not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    texts = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(texts) == 1


def check_main_guard() -> None:
    """Raise an InputError naming the main script when it lacks the ``__main__`` guard (call it once
    a pool of workers broke; it returns when the script has the guard, so the original error stands)."""
    script = unguarded_main()
    if script is not None:
        raise InputError(
            script,
            "__main__",
            "the worker processes died at start: each one re-runs this script (multiprocessing's spawn), "
            'and the script calls evaluate outside an `if __name__ == "__main__":` block',
            'put the call under `if __name__ == "__main__":`, or pass workers=1',
        )
