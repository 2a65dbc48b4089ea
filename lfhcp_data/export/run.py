"""``export_dataset``: a published dataset into another ecosystem's format, at any fsspec URL."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel, ValidationError
from rich.console import Console

from lfhcp_data.dataset.reader import open_dataset
from lfhcp_data.errors import InputError
from lfhcp_data.export.format import EXPORTERS, ExportFormat
from lfhcp_data.export.summary import ExportSummary
from lfhcp_data.store.location import is_remote, refuse_inside_published, store_path


def export_dataset(
    url: str,
    fmt: str,
    dest: str,
    *,
    storage_options: dict[str, Any] | None = None,
    dest_options: dict[str, Any] | None = None,
    console: Console | None = None,
    options: BaseModel | Mapping[str, Any] | None = None,
) -> ExportSummary:
    """Export the published version at ``url`` as ``fmt`` (a name of :data:`EXPORTERS`, e.g. "lerobot"
    or "hf", or an import path of an ExportFormat) into the folder or URL ``dest``.

    ``storage_options`` / ``dest_options`` go to fsspec for the source and the destination.
    ``options`` are the format's options (its model, or a mapping of its keys; default: its
    defaults). The export streams chunk by chunk (memory does not grow with the dataset), shows a
    progress bar on ``console``, and resumes an interrupted export into the same ``dest`` to the
    bytes of an uninterrupted one.
    """
    export_format = EXPORTERS.load(fmt)
    if not isinstance(export_format, ExportFormat):
        raise InputError(
            fmt,
            "--format",
            f"{EXPORTERS.path(fmt)} is a {type(export_format).__name__}, not an ExportFormat",
            "register an lfhcp_data.export.format.ExportFormat",
        )
    chosen = format_options(export_format, fmt, options)
    dataset = open_dataset(url, storage_options)
    if dataset.info.counts.sequences == 0:
        raise InputError(
            url, "counts.sequences", "the dataset holds no sequences", "export a dataset that has some"
        )
    console = console or Console(stderr=True, quiet=True)
    target = store_path(dest, dest_options)
    if not is_remote(target) and target.is_symlink():
        raise InputError(
            dest,
            "--to",
            "is a symbolic link",
            "give the folder itself: an export never writes through a link",
        )
    refuse_inside_published(target, "--to")
    return export_format.write(dataset, target, chosen, console)


def format_options(
    export_format: ExportFormat, fmt: str, options: BaseModel | Mapping[str, Any] | None
) -> BaseModel:
    """The format's options from its model, a mapping of its keys (each error names ``--option KEY``), or None (its defaults)."""
    if isinstance(options, BaseModel):
        if not isinstance(options, export_format.options):
            raise InputError(
                "export_dataset",
                "options",
                f"{type(options).__name__} are not options of the {fmt} format",
                f"pass {export_format.options.__name__}",
            )
        return options
    known = ", ".join(export_format.options.model_fields)
    unknown = sorted(set(options or {}) - set(export_format.options.model_fields))
    if unknown:
        raise InputError(
            f"--option {unknown[0]}",
            fmt,
            "not an option of this format",
            f"give options of the {fmt} format: {known}",
        )
    try:
        return export_format.options.model_validate(dict(options or {}))
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(part) for part in err["loc"]) or "options"
        raise InputError(
            f"--option {key}",
            fmt,
            f"{err['msg']} (got {err.get('input')!r})",
            f"give options of the {fmt} format: {known}",
        ) from None
