"""``view``: a local page to look at what a published dataset holds, one sequence at a time.

``serve(url)`` starts the viewer on 127.0.0.1 and returns it running (``.url``, ``.close()``);
``run_viewer(url)`` serves until interrupted. Modules: ``server`` (routes, static files), ``data``
(the JSON API), ``scene`` (critical points and coverage cells of a sequence), ``static/`` (the page).
"""

from __future__ import annotations

import threading
from typing import Any

from rich.console import Console

from lfhcp_data.view.data import ViewerData
from lfhcp_data.view.server import Viewer

__all__ = ["Viewer", "ViewerData", "run_viewer", "serve"]


def serve(url: str, *, port: int = 0, storage_options: dict[str, Any] | None = None) -> Viewer:
    """Start the viewer of the published version at ``url`` on 127.0.0.1:``port`` (0: any free port)."""
    return Viewer(ViewerData(str(url), storage_options), port)


def run_viewer(
    url: str, *, port: int = 0, storage_options: dict[str, Any] | None = None, console: Console | None = None
) -> None:
    """Serve the viewer until Ctrl-C, printing its address."""
    console = console or Console(stderr=True)
    with serve(url, port=port, storage_options=storage_options) as viewer:
        console.print(f"viewer of {url} at [bold]{viewer.url}[/] (Ctrl-C stops it)", soft_wrap=True)
        try:
            threading.Event().wait()
        except KeyboardInterrupt:
            console.print("viewer stopped")
