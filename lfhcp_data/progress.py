"""Rich progress bars for long work: one look for every stage (rate, ETA, and a closing line)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    Task,
    TaskID,
    TaskProgressColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text


class _RateColumn(TextColumn):
    """Items per second of the task, with the task's unit."""

    def __init__(self) -> None:
        super().__init__("")

    def render(self, task: Task) -> Text:
        speed = task.finished_speed or task.speed
        unit = task.fields.get("unit", "it")
        return Text(f"{speed:,.0f} {unit}/s" if speed else f"- {unit}/s")


@contextmanager
def progress_bar(console: Console, description: str, total: int, unit: str = "it") -> Iterator[Bar]:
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
        yield Bar(progress, task)


class Bar:
    """One running progress bar: :meth:`advance` moves it."""

    def __init__(self, progress: Progress, task: TaskID):
        self._progress, self._task = progress, task

    def advance(self, n: float = 1, status: str | None = None) -> None:
        """Add ``n`` finished items (and optionally replace the status text)."""
        if status is None:
            self._progress.update(self._task, advance=n)
        else:
            self._progress.update(self._task, advance=n, status=status)
