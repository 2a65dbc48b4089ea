"""``export_dataset``: a published dataset into another ecosystem's format, at any fsspec URL."""

from __future__ import annotations

from typing import Any

from rich.console import Console

from ..dataset.reader import open_dataset
from ..errors import InputError
from ..store.location import StorePath, store_path
from .hf import export_hf
from .lerobot import export_lerobot
from .options import HfOptions, LeRobotOptions
from .summary import ExportSummary

FORMATS: dict[str, type[LeRobotOptions] | type[HfOptions]] = {"lerobot": LeRobotOptions, "hf": HfOptions}


def export_dataset(
    url: str,
    fmt: str,
    dest: str,
    *,
    storage_options: dict[str, Any] | None = None,
    dest_options: dict[str, Any] | None = None,
    console: Console | None = None,
    options: LeRobotOptions | HfOptions | None = None,
) -> ExportSummary:
    """Export the published version at ``url`` as ``fmt`` ("lerobot" or "hf") into the folder or URL ``dest``.

    ``storage_options`` / ``dest_options`` go to fsspec for the source and the destination.
    ``options`` default to the format's defaults (LeRobotOptions, HfOptions). The export streams
    chunk by chunk (memory does not grow with the dataset), shows a progress bar on ``console``,
    and resumes an interrupted export into the same ``dest`` to the bytes of an uninterrupted one.
    """
    if fmt not in FORMATS:
        raise InputError("--format", "format", f"{fmt!r} is not an export format", f"use one of {', '.join(FORMATS)}")
    options = options if options is not None else FORMATS[fmt]()
    if not isinstance(options, FORMATS[fmt]):
        raise InputError("export_dataset", "options", f"{type(options).__name__} are not options of the {fmt} format", f"pass {FORMATS[fmt].__name__}")
    dataset = open_dataset(url, storage_options)
    if dataset.info.counts.sequences == 0:
        raise InputError(url, "counts.sequences", "the dataset holds no sequences", "export a dataset that has some")
    console = console or Console(stderr=True, quiet=True)
    target = store_path(dest, dest_options)
    _refuse_inside(store_path(dataset.url), target, dest)
    if isinstance(options, LeRobotOptions):  # the format's own options: checked above
        return export_lerobot(dataset, target, options, console)
    return export_hf(dataset, target, options, console)


def _refuse_inside(source: StorePath, dest: StorePath, label: str) -> None:
    """Refuse a destination inside the source version (a published version is immutable)."""
    if type(source) is type(dest) and str(getattr(dest, "protocol", "")) == str(getattr(source, "protocol", "")):
        inner, outer = str(dest).rstrip("/"), str(source).rstrip("/")
        if inner == outer or inner.startswith(outer + "/"):
            raise InputError(label, "--to", f"is inside the dataset being exported ({source})", "export to a folder outside the published version")
