"""The viewer's page in headless Chromium: it loads, draws a sequence's beams as the API's scan says,
scrubs and plays through the steps, picks sequences from the search, and leaves a screenshot."""

from __future__ import annotations

import asyncio
import base64
import json
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from lfhcp_data.view import Viewer
from tests.view.browser import Browser, chromium

SCENE = "document.getElementById('scene')"
#: Share of the scene's pixels that differ from its background, and distinct colours sampled, for "not blank".
PAINTED, COLOURS = 0.02, 8


def returns(viewer: Viewer, sequence: int, step: int) -> tuple[int, int]:
    """(beams with a return, sum of their ranges in mm) of the API's scan."""
    with urllib.request.urlopen(f"{viewer.url}api/sequence/{sequence}", timeout=30) as response:
        scan = np.array(json.loads(response.read())["scans_mm"][step])
    hit = scan < 5000
    return int(hit.sum()), int(scan[hit].sum())


async def drawn(page: Browser) -> dict:
    return await page.evaluate(f"({{...{SCENE}.dataset}})")


async def painted(page: Browser) -> dict:
    return await page.evaluate(f"""(() => {{
        const c = {SCENE}, d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data, colours = new Set();
        let changed = 0;
        for (let i = 0; i < d.length; i += 4) {{
            if (d[i] !== 251 || d[i + 1] !== 251 || d[i + 2] !== 251) changed++;
            if (i % 400 === 0) colours.add(d[i] + ',' + d[i + 1] + ',' + d[i + 2]);
        }}
        return {{share: changed / (c.width * c.height), colours: colours.size, image: c.toDataURL()}};
    }})()""")


async def session(viewer: Viewer, page: Browser, shot: Path) -> None:
    await page.send("Page.enable")
    await page.send(
        "Emulation.setDeviceMetricsOverride", width=1500, height=900, deviceScaleFactor=1, mobile=False
    )
    await page.send("Page.navigate", url=f"{viewer.url}?sequence=33&step=0")
    await page.wait_for(f"{SCENE}.dataset.ready === 'true' && {SCENE}.dataset.sequence === '33'")
    first = await drawn(page)
    assert first["step"] == "0"
    assert (int(first["beams"]), int(first["beamSumMm"])) == returns(viewer, 33, 0) and int(
        first["beams"]
    ) > 0
    before = await painted(page)
    assert before["share"] > PAINTED and before["colours"] > COLOURS, before["share"]

    await page.evaluate(
        "(() => { const s = document.getElementById('step'); s.value = 30; s.dispatchEvent(new Event('input')); })()"
    )
    await page.wait_for(f"{SCENE}.dataset.step === '30'")
    scrubbed = await drawn(page)
    assert (int(scrubbed["beams"]), int(scrubbed["beamSumMm"])) == returns(viewer, 33, 30)
    assert (await painted(page))["image"] != before["image"]

    await page.evaluate("document.getElementById('play').click()")
    await page.wait_for(
        f"Number({SCENE}.dataset.step) >= 33 || Number({SCENE}.dataset.step) < 30", timeout=10
    )
    await page.evaluate("document.getElementById('play').click()")

    await page.evaluate(
        "(() => { const f = document.getElementById('search'); f.window.value = 8; f.requestSubmit(); })()"
    )
    await page.wait_for(
        "document.querySelectorAll('#list tbody tr').length === 4 && document.querySelector('#list tbody tr').dataset.id === '32'"
    )
    await page.evaluate("document.querySelectorAll('#list tbody tr')[2].click()")
    await page.wait_for(f"{SCENE}.dataset.sequence === '34' && {SCENE}.dataset.step === '0'")
    assert (int((await drawn(page))["beams"]), int((await drawn(page))["beamSumMm"])) == returns(
        viewer, 34, 0
    )

    await page.evaluate(
        "(() => { const s = document.getElementById('step'); s.value = 20; s.dispatchEvent(new Event('input')); })()"
    )
    await page.wait_for(f"{SCENE}.dataset.step === '20'")
    png = base64.b64decode((await page.send("Page.captureScreenshot", format="png"))["data"])
    shot.write_bytes(png)


def test_page_draws_and_scrubs(viewer: Viewer, tmp_path: Path):
    pytest.importorskip("aiohttp")
    binary = chromium()
    browser = Browser(binary, tmp_path / "profile")
    shot = tmp_path / "viewer.png"

    async def run() -> None:
        async with browser as page:
            await session(viewer, page, shot)

    try:
        asyncio.run(run())
    finally:
        browser.close()
    from PIL import Image

    with Image.open(shot) as image:
        assert image.size == (1500, 900)
        pixels = np.asarray(image.convert("RGB").resize((150, 90))).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 50  # a picture, not a blank page
    print(f"screenshot: {shot}")
