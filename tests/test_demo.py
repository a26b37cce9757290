"""The demo page (web/index.html): it loads, detects lines on its bundled photo, and draws them."""

from __future__ import annotations

import pytest

from harness import Harness

pytestmark = pytest.mark.browser


def test_demo_page_detects_and_draws_lines(harness: Harness) -> None:
    page = harness._async._page
    console_before = len(harness.console)

    async def run() -> tuple[str, str, int]:
        await page.goto(harness._async.base_url + "index.html")
        await page.wait_for_function(
            "document.getElementById('status').textContent.includes('segments')"
            " || document.getElementById('status').className === 'error'",
            timeout=60000,
        )
        status = await page.text_content("#status")
        cls = await page.get_attribute("#status", "class") or ""
        # Pixels of the overlay: coloured strokes, not just the dimmed gray photo.
        coloured = await page.evaluate(
            """() => {
                const c = document.getElementById('view');
                const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                let n = 0;
                for (let i = 0; i < d.length; i += 4) {
                    const max = Math.max(d[i], d[i + 1], d[i + 2]);
                    const min = Math.min(d[i], d[i + 1], d[i + 2]);
                    if (max - min > 80) n++;
                }
                return n;
            }"""
        )
        return status, cls, coloured

    try:
        status, cls, coloured = harness._run(run())
    finally:
        harness.open("harness.html")  # leave the shared page as the other tests expect it
    assert cls != "error", status
    count = int(status.split(":")[1].split("segments")[0])
    assert count > 100
    assert coloured > 2000
    errors = [m for m in harness.console[console_before:] if m.startswith(("error", "pageerror"))]
    assert errors == []
