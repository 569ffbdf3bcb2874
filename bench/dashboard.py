"""Slider-release-to-redraw latency of the dashboard in a real browser (Debian chromium).

Starts ``tether-dashboard`` on a free port, opens the page, and for each tab presses
ArrowRight on a slider (a release: one value_throttled event) and times until the page's
plot data (every Bokeh ColumnDataSource) has changed for the last time (no further change
for QUIET seconds): all the tab's plots redrawn. Five presses per tab, one user.
Run: .venv/bin/python bench/dashboard.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.conftest import CHROMIUM, CHROMIUM_FLAGS, server_url  # noqa: E402
from tests.test_server import FINGERPRINT, nudge_slider  # noqa: E402

SLIDERS = ("eps_m", "eps_L", "e", "H")
CHANGED = f"(b) => {{ const f = ({FINGERPRINT})(); return f && f !== b; }}"


QUIET = 1.0  # [s] without a further change after which a redraw counts as complete


def redraw_time(page, before: str, t0: float) -> float:
    """Seconds from t0 to the last change of the page's plot data, once it has changed and
    then stayed the same for QUIET seconds (so every plot of the tab has been redrawn)."""
    page.wait_for_function(CHANGED, arg=before, polling=10, timeout=30_000)
    last, f = time.perf_counter(), page.evaluate(FINGERPRINT)
    while time.perf_counter() - last < QUIET:
        g = page.evaluate(FINGERPRINT)
        if g != f:
            last, f = time.perf_counter(), g
        page.wait_for_timeout(10)
    return last - t0


def measure(page, tab: str, slider: int, presses: int = 5) -> list[float]:
    page.locator(".bk-tab", has_text=tab).first.click()
    page.wait_for_timeout(3000)
    out = []
    for _ in range(presses):
        before = page.evaluate(FINGERPRINT)
        t0 = nudge_slider(page, slider)
        out.append(redraw_time(page, before, t0))
    return out


def main(only: str = "") -> None:
    from playwright.sync_api import sync_playwright

    gen = server_url.__wrapped__()  # the test fixture, as a plain generator
    url = next(gen)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url + "/")
            page.wait_for_function(FINGERPRINT, timeout=60_000)
            # sliders: 0 mass ratio, 1 length ratio, 2 eccentricity, 3 scale height; the map
            # moves its marker on eps_m and is recomputed on e
            for tab, slider, target in (("Time histories", 0, 0.5), ("Time histories", 2, 0.5),
                                        ("Eigenmodes", 0, 0.5),
                                        ("Bifurcation (Fig. 1)", 0, 1.0),
                                        ("Bifurcation (Fig. 1)", 3, 1.0),
                                        ("Parameter map (Fig. 2)", 0, 0.5),
                                        ("Parameter map (Fig. 2)", 2, 0.5), ("Drag", 3, 0.5)):
                if only not in tab:
                    continue
                ts = measure(page, tab, slider)
                name = f"{tab} [{SLIDERS[slider]}]"
                print(f"{name:34s} release -> redrawn: median {statistics.median(ts):.3f} s, "
                      f"max {max(ts):.3f} s (target {target} s)")
            browser.close()
    finally:
        gen.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "")
