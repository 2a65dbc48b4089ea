"""One pattern for a stage's heavy work: cut a range of items into spans, skip the spans already
done, run the rest as parallel tasks behind one progress bar, and hand each result to the driver.

``sample`` (windows, its pool and sample passes), ``render`` (screening, then shards) and
``coverage`` (sequences) all work this way::

    parts = spans(len(windows), config.windows_per_task)
    run_spans(executor, console, "sample", "windows", parts, make_task, sample_task,
              done=lambda span: part_file(span).name in listed)

What "done" means is the stage's own business (a part file in its scratch folder, a shard in the
dataset, nothing for a pass kept in memory), as is what a result becomes (``on_result``): the
pattern owns what is left to do, the order of submission and the progress.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

from rich.console import Console

from lfhcp_data.executors import Executor
from lfhcp_data.progress import progress_bar

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Span:
    """Items ``start`` ... ``stop - 1`` of a pass, the ``index``-th span of it."""

    index: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start


def spans(total: int, step: int) -> list[Span]:
    """``total`` items cut into spans of ``step`` (the last one shorter), in order."""
    if step < 1:
        raise ValueError(f"a span holds at least one item, not {step}")
    return [Span(i, a, min(a + step, total)) for i, a in enumerate(range(0, total, step))]


def run_spans(
    executor: Executor,
    console: Console,
    label: str,
    unit: str,
    parts: Sequence[Span],
    task: Callable[[Span], T],
    fn: Callable[[T], R],
    *,
    done: Callable[[Span], bool] | None = None,
    on_result: Callable[[Span, R], str | None] | None = None,
) -> list[Span]:
    """Run ``fn`` on the task of every span not ``done``, with a progress bar ``label`` counting ``unit``s.

    Tasks are built as they are submitted (``task(span)``), so a big pass never holds them all. The
    bar starts at the items already done; ``on_result(span, result)`` runs in the driver as each task
    finishes, and what it returns (if anything) becomes the bar's status text. Returns the spans
    that ran.
    """
    todo = [span for span in parts if done is None or not done(span)]
    total = sum(span.size for span in parts)
    submitted: dict[int, tuple[Span, T]] = {}  # the executor hands back the task object it was given

    def tasks():
        for span in todo:
            made = task(span)
            submitted[id(made)] = (span, made)
            yield made

    with progress_bar(console, label, total, unit=unit) as bar:
        bar.advance(total - sum(span.size for span in todo))

        def finished(made: T, result: R) -> None:
            span, _ = submitted.pop(id(made))
            status = on_result(span, result) if on_result is not None else None
            bar.advance(span.size, status=status)

        executor.run(fn, tasks(), finished)
    return todo
