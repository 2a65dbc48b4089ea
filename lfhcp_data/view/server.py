"""The viewer's local web server: the page's static files and the JSON API, bound to 127.0.0.1 only.

Routes::

    GET /                      the page (static/index.html)
    GET /static/<file>         its script and style sheet (no CDN: the page works offline)
    GET /api/info              dataset summary and the geometry of a sequence
    GET /api/sequences?id=&window=&kind=&split=&offset=&limit=    one page of matching sequences
    GET /api/sequence/<id>     one sequence's arrays and what is derived from them

Built on the standard library's ``ThreadingHTTPServer``: one thread per request, no dependency.
"""

from __future__ import annotations

import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlsplit

from lfhcp_data.errors import LfhcpError
from lfhcp_data.view.data import ViewerData

HOST = "127.0.0.1"
STATIC = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}


class Viewer:
    """A running viewer: ``url`` is its page; ``close()`` (or leaving a ``with`` block) stops it."""

    def __init__(self, data: ViewerData, port: int = 0):
        self.data = data
        self.server = ThreadingHTTPServer((HOST, port), _handler(data))
        self.server.daemon_threads = True
        self.port = int(self.server.server_address[1])
        self.url = f"http://{HOST}:{self.port}/"
        self._thread = threading.Thread(target=self.server.serve_forever, name="lfhcp-viewer", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop serving and release the port."""
        self.server.shutdown()
        self.server.server_close()
        self._thread.join()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _handler(data: ViewerData) -> type[BaseHTTPRequestHandler]:
    """A request handler class bound to ``data``."""

    class Handler(BaseHTTPRequestHandler):
        server_version = "lfhcp-viewer"

        def do_GET(self) -> None:
            parts = urlsplit(self.path)
            query = {k: v[-1] for k, v in parse_qs(parts.query).items()}
            path = parts.path.rstrip("/") or "/"
            try:
                if path == "/":
                    self._static("index.html")
                elif path.startswith("/static/"):
                    self._static(path.removeprefix("/static/"))
                elif path == "/api/info":
                    self._json(data.info())
                elif path == "/api/sequences":
                    self._json(data.sequences(query))
                elif path.startswith("/api/sequence/") and path.removeprefix("/api/sequence/").isdigit():
                    self._json(data.sequence(int(path.removeprefix("/api/sequence/"))))
                else:
                    self._json({"error": f"no such page: {parts.path}"}, HTTPStatus.NOT_FOUND)
            except LfhcpError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)

        def _static(self, name: str) -> None:
            if name not in STATIC:
                self._json({"error": f"no such file: {name}"}, HTTPStatus.NOT_FOUND)
                return
            self._send(resources.files(__package__).joinpath("static", name).read_bytes(), STATIC[name])

        def _json(self, document: Any, status: HTTPStatus = HTTPStatus.OK) -> None:
            self._send(json.dumps(document, separators=(",", ":")).encode(), "application/json", status)

        def _send(self, body: bytes, content_type: str, status: HTTPStatus = HTTPStatus.OK) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: Any) -> None:
            """Quiet: the command prints the page's address, not every request."""

    return Handler
