"""Headless Chromium driven over its DevTools protocol (a websocket, through aiohttp), for the viewer's page tests.

Chromium runs as a dozen processes (zygotes, renderers, GPU, network, crash handlers). It starts in a
process group of its own, which ``close`` ends as a whole, and dies with the process that started
it (``PR_SET_PDEATHSIG``), so neither a closed browser nor a killed test leaves any of them running.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1500,900",
    "--remote-debugging-port=0",
)
#: Seconds the group gets to end after SIGTERM before the rest of it is killed.
GRACE_S = 10
#: Runs in a fresh interpreter between the test process and Chromium, then becomes Chromium: asks for
#: SIGKILL when the test process ends (PR_SET_PDEATHSIG, kept across exec), unless it already has.
#: A preexec_fn would do this inside the forked test process, which is unsafe while the viewer's
#: threads run.
DIE_WITH_PARENT = (
    "import ctypes, os, signal, sys; "
    "ctypes.CDLL(None).prctl(1, signal.SIGKILL, 0, 0, 0) == 0 or sys.exit('prctl(PR_SET_PDEATHSIG) failed'); "
    "os.getppid() == int(sys.argv[1]) or sys.exit('the test process is gone'); "
    "os.execv(sys.argv[2], sys.argv[2:])"
)


def chromium() -> str:
    """The Chromium binary; a skip saying where it comes from (a failure under CI=true) when it is missing."""
    found = next(
        (p for name in ("chromium", "chromium-browser", "google-chrome") if (p := shutil.which(name))), None
    )
    if found is None:
        message = "headless Chromium is not installed: .ci/run installs it (the Debian package chromium); tests never install it"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return found


class Browser:
    """One Chromium (its own process group) with a fresh profile, and its first page over CDP.

    Start it from a thread that outlives the browser: it dies when that thread ends.
    """

    def __init__(self, binary: str, profile: Path):
        self.profile = profile
        self.process = subprocess.Popen(
            [
                sys.executable,
                "-c",
                DIE_WITH_PARENT,
                str(os.getpid()),
                binary,
                *FLAGS,
                f"--user-data-dir={profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        active = profile / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not (active.is_file() and len(active.read_text().split()) >= 2):
            if time.monotonic() > deadline or self.process.poll() is not None:
                self.close()
                raise RuntimeError("Chromium did not open its DevTools port")
            time.sleep(0.1)
        self.port = int(active.read_text().split()[0])
        self._ids = itertools.count(1)

    async def __aenter__(self) -> Browser:
        import aiohttp

        self.session = aiohttp.ClientSession()
        async with self.session.get(f"http://127.0.0.1:{self.port}/json/list") as response:
            targets = await response.json(content_type=None)
        page = next(t for t in targets if t["type"] == "page")
        self.ws = await self.session.ws_connect(page["webSocketDebuggerUrl"], max_msg_size=0)
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.ws.close()
        await self.session.close()

    async def send(self, method: str, **params: Any) -> dict[str, Any]:
        """One CDP command's result (events in between are skipped)."""
        ident = next(self._ids)
        await self.ws.send_str(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            message = json.loads((await self.ws.receive()).data)
            if message.get("id") == ident:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message["result"]

    async def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises awaited)."""
        result = await self.send(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        if "exceptionDetails" in result:
            raise RuntimeError(result["exceptionDetails"])
        return result["result"].get("value")

    async def wait_for(self, expression: str, timeout: float = 30) -> Any:
        """Poll an expression until it is truthy (an exception, e.g. while the page loads, counts as false); its value."""
        deadline = time.monotonic() + timeout
        guarded = f"(() => {{ try {{ return {expression}; }} catch (e) {{ return false; }} }})()"
        while time.monotonic() < deadline:
            if value := await self.evaluate(guarded):
                return value
            await asyncio.sleep(0.05)
        raise TimeoutError(f"never true: {expression}")

    def close(self) -> None:
        """End every process of the browser: SIGTERM to its group, SIGKILL for what is left after
        GRACE_S (its group, and any process of its profile that left the group), and wait until
        none runs, so the caller finds nothing of it."""
        group = self.process.pid  # a new session: its group id is the leader's pid
        with contextlib.suppress(ProcessLookupError):
            os.killpg(group, signal.SIGTERM)
        deadline = time.monotonic() + GRACE_S
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(GRACE_S)
        while self._running(group) and time.monotonic() < deadline:
            time.sleep(0.05)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(group, signal.SIGKILL)
        for pid in self._running(group):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        self.process.wait(GRACE_S)
        deadline = time.monotonic() + GRACE_S
        while (
            self._running(group) and time.monotonic() < deadline
        ):  # a SIGKILLed process takes a moment to go
            time.sleep(0.05)

    def _running(self, group: int) -> list[int]:
        """The live (not zombie) processes of ``group`` or of this browser's profile."""
        profile = f"--user-data-dir={self.profile}".encode()
        found = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                stat = (entry / "stat").read_text()
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[0] != "Z" and (int(fields[2]) == group or profile in cmdline):
                found.append(int(entry.name))
        return found
