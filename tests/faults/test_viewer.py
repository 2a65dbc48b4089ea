"""Issue 23, items 11 (second half), 13-16 and 19: the viewer is a server on a port other programs and
pages can reach, and its page test drives a Chromium.

- a second ``view --port P`` on a port in use is refused in one error line that suggests ``--port 0``;
- hostile path and query parameters (5,000 digits, ``\\xb2`` which passes ``str.isdigit()``, digits of
  other scripts that ``int()`` takes) get a 4xx answer, never a closed connection and a traceback;
- hundreds of concurrent and idle connections: every request answered, the thread count bounded,
  idle connections closed by the server;
- a request whose ``Host`` is not the viewer's own (DNS rebinding) gets a 4xx and no data;
- the page shows the API's error when a sequence cannot be read (in headless Chromium);
- the Chromium helper leaves no Chromium process, after ``close`` or when its test process dies.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from lfhcp_data.view import Viewer, serve
from tests.faults.support import (
    CHILD_ENV,
    REPO,
    assert_refused,
    kill_all,
    run_cli,
    shard_file,
    shard_index,
    wait_until,
)
from tests.view.browser import Browser, chromium

ANSWER_TIMEOUT_S = 60.0  # seconds a request may wait for its answer under load before it counts as lost
IDLE_CONNECTIONS = 300
CONCURRENT_REQUESTS = 200
THREAD_BOUND = 40  # threads the viewer may add, however many connections are open
IDLE_CLOSED_S = 60.0  # seconds within which the server closes a connection that never sends a byte


@pytest.fixture
def viewer(dataset: Path) -> Iterator[Viewer]:
    with serve(str(dataset)) as running:
        yield running


def exchange(port: int, request: bytes, timeout: float = ANSWER_TIMEOUT_S) -> tuple[int | None, bytes]:
    """Send raw ``request`` bytes; (status, body) of the answer, status None when the server closed
    the connection without one."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as conn:
        conn.sendall(request)
        reply = b""
        while chunk := conn.recv(65536):
            reply += chunk
    if not reply:
        return None, b""
    head, _, body = reply.partition(b"\r\n\r\n")
    return int(head.split(b" ", 2)[1]), body


def get(port: int, target: bytes, host: bytes | None = None) -> tuple[int | None, bytes]:
    """GET ``target`` with ``Host: host`` (the viewer's own by default)."""
    host = f"127.0.0.1:{port}".encode() if host is None else host
    return exchange(port, b"GET " + target + b" HTTP/1.1\r\nHost: " + host + b"\r\nConnection: close\r\n\r\n")


# --- 11b: the port is taken -----------------------------------------------------------------------


def test_a_second_viewer_on_a_port_in_use_is_refused_in_one_line(dataset: Path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        outcome = run_cli("view", str(dataset), "--port", str(port), timeout=120)
    match = assert_refused(outcome, f"127.0.0.1:{port}", "--port")
    assert "in use" in match["problem"] and "--port 0" in match["fix"], match.string


# --- 13: hostile parameters -------------------------------------------------------------------------

HOSTILE = {
    "5,000 digits": b"/api/sequence/" + b"7" * 5000,
    "superscript two": b"/api/sequence/\xb2",
    "Arabic-Indic one (UTF-8)": b"/api/sequence/\xd9\xa1",
    "signed": b"/api/sequence/+3",
    "a page id of 5,000 digits": b"/api/sequences?id=" + b"1" * 5000,
    "an offset of 5,000 digits": b"/api/sequences?offset=" + b"9" * 5000,
    "a limit of superscript two": b"/api/sequences?limit=%C2%B2",
    "a window in Arabic-Indic digits": b"/api/sequences?window=%D9%A1",
    "an id with spaces": b"/api/sequences?id=%201%20",
    "an id with an underscore": b"/api/sequences?id=1_0",
    "a kind of 5,000 letters": b"/api/sequences?kind=" + b"x" * 5000,
}


@pytest.mark.parametrize("target", list(HOSTILE.values()), ids=list(HOSTILE))
def test_hostile_parameters_get_a_4xx_answer_not_a_crash(
    viewer: Viewer, target: bytes, capfd: pytest.CaptureFixture[str]
):
    status, body = get(viewer.port, target)
    assert status is not None, "the server closed the connection without an answer"
    assert 400 <= status < 500, f"answered {status}: {body[:300]!r}"
    error = json.loads(body)["error"]
    assert len(error) < 1000, f"the error quotes the whole input ({len(error)} characters)"
    assert get(viewer.port, b"/api/info")[0] == 200, "the server stopped answering"
    assert "Traceback" not in capfd.readouterr().err, "the handler logged a traceback"


TRAVERSALS = [
    b"/static/../data.py",
    b"/static/..%2fdata.py",
    b"/static/%2e%2e/data.py",
    b"/static/..%5cdata.py",
    b"/static/....//data.py",
    b"/static//etc/passwd",
    b"/static/%2fetc%2fpasswd",
    b"/static/app.js/../../data.py",
    b"/static/app.js%00.py",
    b"/../../../../etc/passwd",
    b"/static/\xc0\xae\xc0\xae/data.py",
]


@pytest.mark.parametrize("target", TRAVERSALS, ids=[t.decode("latin-1") for t in TRAVERSALS])
def test_path_traversals_stay_refused(viewer: Viewer, target: bytes):
    """Guard: no spelling of ``..`` reaches a file beside the page's three."""
    status, body = get(viewer.port, target)
    assert status is not None and 400 <= status < 500, f"answered {status}: {body[:200]!r}"
    assert b"import" not in body and b"root:" not in body


# --- 14: many connections -----------------------------------------------------------------------------


async def fetch(port: int, target: str) -> int | str:
    """The status of one GET, or what went wrong (a reset, no answer within ANSWER_TIMEOUT_S)."""
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), ANSWER_TIMEOUT_S)
        writer.write(f"GET {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        reply = await asyncio.wait_for(reader.read(), ANSWER_TIMEOUT_S)
        writer.close()
    except (TimeoutError, OSError) as exc:
        return type(exc).__name__
    return int(reply.split(b" ", 2)[1]) if reply else "closed without an answer"


async def closed_by_server(reader: asyncio.StreamReader, deadline: float) -> bool:
    """Whether the server closes an idle connection (EOF or reset) before ``deadline`` (monotonic)."""
    try:
        await asyncio.wait_for(reader.read(), max(0.0, deadline - time.monotonic()))
    except ConnectionError:
        return True
    except TimeoutError:
        return False
    return True


def test_many_concurrent_and_idle_connections_are_answered_by_a_bounded_pool(viewer: Viewer):
    port, baseline = viewer.port, threading.active_count()
    targets = ["/", "/api/info", "/api/sequences?limit=5", *(f"/api/sequence/{i}" for i in range(0, 48, 6))]
    peak = [baseline]

    async def sample_threads() -> None:
        while True:
            peak[0] = max(peak[0], threading.active_count())
            await asyncio.sleep(0.02)

    async def scenario() -> tuple[list[int | str], list[bool]]:
        sampler = asyncio.create_task(sample_threads())
        opened = time.monotonic()
        idle = [await asyncio.open_connection("127.0.0.1", port) for _ in range(IDLE_CONNECTIONS)]
        await asyncio.sleep(1.0)  # let the server take them all in
        statuses = await asyncio.gather(
            *(fetch(port, targets[i % len(targets)]) for i in range(CONCURRENT_REQUESTS))
        )
        closed = await asyncio.gather(*(closed_by_server(r, opened + IDLE_CLOSED_S) for r, _ in idle))
        for _, writer in idle:
            writer.close()
        sampler.cancel()
        return list(statuses), list(closed)

    statuses, closed = asyncio.run(scenario())
    lost = [s for s in statuses if s != 200]
    assert not lost, (
        f"{len(lost)} of {CONCURRENT_REQUESTS} requests not answered 200: {sorted(set(map(str, lost)))}"
    )
    assert peak[0] - baseline <= THREAD_BOUND, (
        f"the viewer took {peak[0] - baseline} threads for {IDLE_CONNECTIONS} idle and "
        f"{CONCURRENT_REQUESTS} concurrent connections"
    )
    assert all(closed), (
        f"{closed.count(False)} of {IDLE_CONNECTIONS} idle connections still open after {IDLE_CLOSED_S:.0f} s"
    )


# --- 15: DNS rebinding ------------------------------------------------------------------------------


def test_only_the_viewers_own_host_names_get_data(viewer: Viewer):
    port = viewer.port
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}"):
        status, body = get(port, b"/api/info", host.encode())
        assert status == 200 and b"fingerprint" in body, f"Host: {host} answered {status}"
    for host in (
        b"attacker.example",
        f"attacker.example:{port}".encode(),
        f"localhost.attacker.example:{port}".encode(),
        f"127.0.0.1:{port + 1}".encode(),
        b"127.0.0.1",
        b"",
    ):
        for target in (b"/api/info", b"/api/sequence/0", b"/api/sequences", b"/"):
            status, body = get(port, target, host)
            assert status in (403, 421), f"Host: {host!r} {target!r} answered {status}"
            assert b"fingerprint" not in body and b"scans_mm" not in body and b"<canvas" not in body
    no_host = exchange(port, b"GET /api/info HTTP/1.0\r\n\r\n")
    assert no_host[0] in (403, 421) and b"fingerprint" not in no_host[1]
    absolute = exchange(
        port, f"GET http://attacker.example/api/info HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode()
    )
    assert absolute[0] is not None and 400 <= absolute[0] < 500 and b"fingerprint" not in absolute[1]


# --- 16: the page shows errors ------------------------------------------------------------------------


def corrupt_scans_chunk(dataset: Path, shard: int) -> None:
    """Overwrite the first chunk's bytes of a ``scans`` shard with garbage (its index left intact)."""
    path = shard_file(dataset, "scans", shard)
    blob = bytearray(path.read_bytes())
    offset, nbytes = shard_index(bytes(blob), 2)[0]
    blob[offset : offset + nbytes] = bytes(range(256)) * (nbytes // 256) + bytes(nbytes % 256)
    path.write_bytes(bytes(blob))


def test_the_page_shows_the_apis_error_for_a_sequence_it_cannot_read(dataset: Path, tmp_path: Path):
    pytest.importorskip("aiohttp")
    binary = chromium()
    corrupt_scans_chunk(dataset, shard=1)  # sequences 16-23
    with serve(str(dataset)) as viewer:
        try:
            urllib.request.urlopen(f"{viewer.url}api/sequence/20", timeout=30)
            pytest.fail("the API served sequence 20 from a corrupted chunk")
        except urllib.error.HTTPError as exc:
            assert exc.code == 400
            api_error = json.loads(exc.read())["error"]
        assert "scans" in api_error
        browser = Browser(binary, tmp_path / "profile")

        async def run() -> str:
            async with browser as page:
                await page.send("Page.navigate", url=viewer.url)
                await page.wait_for("document.getElementById('scene').dataset.sequence === '0'")
                await page.evaluate("document.querySelector('#list tbody tr[data-id=\"20\"]').click()")
                return await page.wait_for(
                    "(() => { const e = document.querySelector('[role=alert]');"
                    " return e && !e.hidden && e.offsetParent !== null && e.textContent; })()",
                    timeout=15,
                )

        try:
            shown = asyncio.run(run())
        finally:
            browser.close()
    assert api_error in shown, f"the page shows {shown!r}, the API said {api_error!r}"


# --- 19: the Chromium helper leaves nothing running -------------------------------------------------


def chromium_processes(profile: Path, marker: str) -> list[int]:
    """Running processes of the Chromium using ``profile``: those naming it on their command line,
    and those carrying ``marker`` in their environment (the crash handlers, which name neither)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
            environ = (entry / "environ").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        if stat[stat.rindex(")") + 2] != "Z" and (
            str(profile).encode() in cmdline or marker.encode() in environ
        ):
            found.append(int(entry.name))
    return found


def test_the_browser_helper_leaves_no_chromium_process_after_close(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    pytest.importorskip("aiohttp")
    binary = chromium()
    marker, profile = f"LFHCP_CHROMIUM_TEST={os.getpid()}-close", tmp_path / "profile"
    monkeypatch.setenv(*marker.split("="))
    assert chromium_processes(profile, marker) == []
    browser = Browser(binary, profile)

    async def run() -> None:
        async with browser as page:
            await page.send("Page.navigate", url="data:text/html,<p>hello</p>")
            await page.wait_for("document.body && document.body.textContent === 'hello'")

    try:
        asyncio.run(run())
        running = chromium_processes(profile, marker)
        assert len(running) > 1, running
    finally:
        browser.close()
    left = chromium_processes(profile, marker)
    kill_all(left)
    assert left == [], f"{len(left)} of {len(running)} Chromium processes still running after close()"


DRIVER = (
    "import sys, time; from pathlib import Path; from tests.view.browser import Browser, chromium; "
    "browser = Browser(chromium(), Path(sys.argv[1])); print(browser.process.pid, flush=True); time.sleep(600)"
)


def test_the_browser_helper_leaves_no_chromium_process_when_its_test_process_dies(tmp_path: Path):
    """A test killed mid-way (a timeout, a killed xdist worker) runs no ``close``: Chromium goes with it."""
    chromium()
    marker, profile = f"LFHCP_CHROMIUM_TEST={os.getpid()}-killed", tmp_path / "profile"
    env = {**CHILD_ENV, "LFHCP_CHROMIUM_TEST": marker.split("=", 1)[1]}
    driver = subprocess.Popen(
        [sys.executable, "-c", DRIVER, str(profile)], cwd=REPO, env=env, stdout=subprocess.PIPE, text=True
    )
    try:
        assert driver.stdout is not None and driver.stdout.readline().strip(), "the browser did not start"
        assert wait_until(lambda: len(chromium_processes(profile, marker)) > 1, 30)
        running = chromium_processes(profile, marker)
        driver.send_signal(signal.SIGKILL)
        driver.wait(30)
        gone = wait_until(lambda: not chromium_processes(profile, marker), 10)
        left = chromium_processes(profile, marker)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait(30)
        kill_all(chromium_processes(profile, marker))
    assert gone, (
        f"{len(left)} of {len(running)} Chromium processes still running 10 s after their test process died"
    )
