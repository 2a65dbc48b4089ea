"""The viewer's local web server: the page's static files and the JSON API, bound to 127.0.0.1 only.

Routes::

    GET /                      the page (static/index.html)
    GET /static/<file>         its script and style sheet (no CDN: the page works offline)
    GET /api/info              dataset summary and the geometry of a sequence
    GET /api/sequences?id=&window=&kind=&split=&offset=&limit=    one page of matching sequences
    GET /api/sequence/<id>     one sequence's arrays and what is derived from them

Any page on the machine can reach the port, so the server holds under load and hostile input:
a connection waits without a thread until it sends something, then one of ``WORKERS`` threads
answers it; one that stays silent for ``IDLE_TIMEOUT_S`` is closed, one a worker holds for
``REQUEST_DEADLINE_S`` is cut, and beyond ``MAX_OPEN`` connections the one idle longest goes. Only requests naming the viewer itself in ``Host``
(``127.0.0.1:PORT``, ``localhost:PORT``) get an answer, so a DNS-rebinding page reads nothing.
Standard library only.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import selectors
import socket
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, HTTPServer
from importlib import resources
from typing import Any, cast
from urllib.parse import parse_qs, urlsplit

from lfhcp_data.errors import InputError, LfhcpError
from lfhcp_data.view.data import ViewerData, parse_count, shown

HOST = "127.0.0.1"
STATIC = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}
WORKERS = 8  # threads answering requests (reading a sequence is serialised anyway)
BACKLOG = 128  # connections the kernel queues before they are accepted
MAX_OPEN = 256  # connections held at once, waiting or being answered
IDLE_TIMEOUT_S = 10.0  # a connection silent this long is closed, before its request or within it
REQUEST_DEADLINE_S = 60.0  # a worker's connection is cut after this long, however slowly it trickles


class Viewer:
    """A running viewer: ``url`` is its page; ``close()`` (or leaving a ``with`` block) stops it."""

    def __init__(self, data: ViewerData, port: int = 0):
        self.data = data
        try:
            self.server = _Server((HOST, port), _handler(data))
        except OSError as exc:
            in_use = exc.errno == errno.EADDRINUSE
            raise InputError(
                f"{HOST}:{port}",
                "--port",
                f"port {port} is in use by another program" if in_use else f"cannot listen: {exc.strerror}",
                "stop that program or pick another --port; --port 0 takes any free one",
            ) from None
        self.port = int(self.server.server_address[1])
        self.url = f"http://{HOST}:{self.port}/"
        self._thread = threading.Thread(target=self.server.run, name="lfhcp-viewer", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop serving (cutting the connections still open) and release the port."""
        self.server.stop()
        self._thread.join()
        self.server.close_all()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Server(HTTPServer):
    """An HTTPServer whose connections wait in a selector until readable, then go to a bounded pool."""

    request_queue_size = BACKLOG

    def __init__(self, address: tuple[str, int], handler: type[BaseHTTPRequestHandler]):
        super().__init__(address, handler)
        port = int(self.server_address[1])
        self.hosts = {f"{HOST}:{port}", f"localhost:{port}"} | ({HOST, "localhost"} if port == 80 else set())
        self.pool = ThreadPoolExecutor(WORKERS, thread_name_prefix="lfhcp-viewer-request")
        self.waiting: dict[socket.socket, tuple[float, Any]] = {}  # -> (accepted at, peer), oldest first
        self.answering: dict[socket.socket, float] = {}  # handed to the pool -> cut at (under _lock)
        self._lock = threading.Lock()
        self._stopping = False
        self._wake, self._waker = socket.socketpair()

    def run(self) -> None:
        """Accept connections, hand each to the pool once it has sent something, close silent ones
        and cut those a worker has held for REQUEST_DEADLINE_S."""
        self.socket.setblocking(False)
        with selectors.DefaultSelector() as selector:
            selector.register(self.socket, selectors.EVENT_READ)
            selector.register(self._wake, selectors.EVENT_READ)
            while not self._stopping:
                for key, _ in selector.select(self._timeout()):
                    if key.fileobj is self.socket:
                        self._accept(selector)
                    elif key.fileobj is not self._wake:
                        conn = cast(socket.socket, key.fileobj)
                        selector.unregister(conn)
                        _, address = self.waiting.pop(conn)
                        with self._lock:
                            self.answering[conn] = time.monotonic() + REQUEST_DEADLINE_S
                        self.pool.submit(self._answer, conn, address)
                now = time.monotonic()
                for conn in [c for c, (at, _) in self.waiting.items() if at + IDLE_TIMEOUT_S <= now]:
                    self._drop(selector, conn)
                with self._lock:
                    for conn in [c for c, cut in self.answering.items() if cut <= now]:
                        with contextlib.suppress(OSError):  # the worker's read or write ends; it closes it
                            conn.shutdown(socket.SHUT_RDWR)
                        self.answering[conn] = math.inf
            for conn in list(self.waiting):
                self._drop(selector, conn)

    def _timeout(self) -> float | None:
        """Seconds until the next waiting connection times out or the next request is cut (None: never)."""
        oldest = next(iter(self.waiting.values()), None)
        with self._lock:
            cut = min(self.answering.values(), default=math.inf)
        deadline = min(cut, math.inf if oldest is None else oldest[0] + IDLE_TIMEOUT_S)
        return None if deadline == math.inf else max(0.0, deadline - time.monotonic())

    def _accept(self, selector: selectors.BaseSelector) -> None:
        """Take every connection the kernel queued, making room by closing the longest idle ones."""
        while True:
            try:
                conn, address = self.socket.accept()
            except OSError:  # none left (or out of file descriptors: tried again on the next round)
                return
            with self._lock:
                full = len(self.waiting) + len(self.answering) >= MAX_OPEN
            if full and self.waiting:
                self._drop(selector, next(iter(self.waiting)))
            elif full:
                conn.close()
                continue
            self.waiting[conn] = (time.monotonic(), address)
            selector.register(conn, selectors.EVENT_READ)

    def _drop(self, selector: selectors.BaseSelector, conn: socket.socket) -> None:
        """Close a connection that never sent anything."""
        selector.unregister(conn)
        del self.waiting[conn]
        conn.close()

    def _answer(self, conn: socket.socket, address: Any) -> None:
        """In a pool thread: read and answer one request, then close the connection."""
        try:
            self.finish_request(conn, address)
        except (ConnectionError, TimeoutError):
            pass  # the client went away, stayed silent too long or was cut: nobody to answer
        except Exception:
            self.handle_error(conn, address)
        finally:
            with self._lock:
                del self.answering[conn]
            self.shutdown_request(conn)

    def stop(self) -> None:
        """Make ``run`` return (from another thread)."""
        self._stopping = True
        self._waker.send(b"x")

    def close_all(self) -> None:
        """After ``run`` returned: cut the connections still open, wait for the pool, release every socket."""
        with self._lock:
            for conn in self.answering:
                with contextlib.suppress(OSError):
                    conn.shutdown(socket.SHUT_RDWR)
        self.pool.shutdown(wait=True)
        self.server_close()
        self._wake.close()
        self._waker.close()


def _handler(data: ViewerData) -> type[BaseHTTPRequestHandler]:
    """A request handler class bound to ``data``."""

    class Handler(BaseHTTPRequestHandler):
        server_version = "lfhcp-viewer"
        timeout = IDLE_TIMEOUT_S  # of every read and write on the connection

        def do_GET(self) -> None:
            own, hosts = cast(_Server, self.server).hosts, self.headers.get_all("Host") or []
            if len(hosts) != 1 or hosts[0].lower() not in own:  # a DNS-rebinding page names its own host
                names = " or ".join(sorted(own))
                self._json(
                    {"error": f"this viewer answers only Host {names}"}, HTTPStatus.MISDIRECTED_REQUEST
                )
                return
            if not self.path.startswith("/"):
                self._json({"error": "give the path alone, not a full address"}, HTTPStatus.BAD_REQUEST)
                return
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
                elif path.startswith("/api/sequence/"):
                    text = path.removeprefix("/api/sequence/")
                    self._json(data.sequence(parse_count(text, "/api/sequence", "id")))
                else:
                    self._json({"error": f"no such page: {shown(parts.path)}"}, HTTPStatus.NOT_FOUND)
            except LfhcpError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)

        def _static(self, name: str) -> None:
            if name not in STATIC:
                self._json({"error": f"no such file: {shown(name)}"}, HTTPStatus.NOT_FOUND)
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
