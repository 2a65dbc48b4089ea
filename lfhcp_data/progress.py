"""Rich progress bars for long work: one look for every stage (rate, ETA, and a closing line)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


class _RateColumn(TextColumn):
    """Items per second of the task, with the task's unit."""

    def __init__(self) -> None:
        super().__init__("")

    def render(self, task):  # type: ignore[no-untyped-def]
        speed = task.finished_speed or task.speed
        unit = task.fields.get("unit", "it")
        return f"{speed:,.0f} {unit}/s" if speed else f"- {unit}/s"


@contextmanager
def progress_bar(console: Console, description: str, total: int, unit: str = "it") -> Iterator[Progress]:
    """A progress bar with count, rate, elapsed and ETA; yields a bar whose ``.advance(n, status)`` moves it.

    Usage::

        with progress_bar(console, "window", total) as bar:
            bar.advance(n)
    """
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TaskProgressColumn(),
        _RateColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[status]}"),
        console=console,
        transient=False,
    )
    task = progress.add_task(description, total=total, unit=unit, status="")
    with progress:
        yield _Bar(progress, task)


class _Bar:
    def __init__(self, progress: Progress, task: int):
        self._progress, self._task = progress, task

    def advance(self, n: int = 1, status: str | None = None) -> None:
        """Add ``n`` finished items (and optionally replace the status text)."""
        kwargs = {} if status is None else {"status": status}
        self._progress.update(self._task, advance=n, **kwargs)

