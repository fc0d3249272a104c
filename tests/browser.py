"""The report as a reader's browser shows it: Debian's chromium, headless, runs a check in the page."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

_CHECK = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const ids = new Set([...document.querySelectorAll('[id]')].map(e => e.id));
  const W = document.documentElement.clientWidth;
  const out = document.createElement('pre');
  out.id = 'browser-check';
  out.textContent = JSON.stringify({
    images: imgs.length,
    broken: imgs.filter(i => !i.complete || i.naturalWidth === 0).map(i => i.getAttribute('src')),
    bad_anchors: [...document.querySelectorAll('a[href^="#"]')].map(a => a.getAttribute('href').slice(1))
      .filter(h => !ids.has(h)),
    overflow_px: document.documentElement.scrollWidth - W,
    scrolled_tables: [...document.querySelectorAll('div.scroll')].filter(d => d.scrollWidth > d.clientWidth).length,
    width: W,
  });
  document.body.appendChild(out);
});
</script>"""


def chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def check_in_browser(folder: Path, width: int = 1280) -> dict:
    """Open ``folder/index.html`` in headless chromium at ``width`` px and return what the page
    found once loaded: figures shown and broken, contents links without a target, how
    far the page scrolls sideways (a table or figure wider than the window), and how many
    tables are wider than the page and scroll in their own box."""
    page = folder / ".browser-check.html"
    page.write_text((folder / "index.html").read_text().replace("</body>", _CHECK + "</body>"))
    try:
        proc = subprocess.run(
            [
                chromium(),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                f"--window-size={width},900",
                "--virtual-time-budget=10000",
                "--dump-dom",
                page.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        page.unlink()
    found = re.search(r'<pre id="browser-check">(.*?)</pre>', proc.stdout, re.S)
    if not found:
        raise AssertionError(f"chromium ran no check (exit {proc.returncode}): {proc.stderr[-1000:]}")
    return json.loads(found.group(1))
