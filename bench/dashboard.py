"""Slider-release-to-redraw latency of the dashboard in a real browser (Debian chromium).

Starts ``tether-dashboard`` on a free port, opens the page, and for each tab presses
ArrowRight on a slider (a release: one value_throttled event). The page itself records the
key press (the keydown event's time stamp) and every change the server makes to a plot's
data, an axis range or a text pane (a BokehJS document listener), each followed by two
animation frames and a task, so that the time taken includes BokehJS painting the change.
Three latencies: from the key press to the end of the first change's paint (the release's
first stage: the target is 0.3 s on every tab), to that of its first change of a plot's
data (a text pane of another view, the sidebar's mission card, may change before the tab's
plots do), and to the end of the last change's paint (every refinement: once the server's
``/sessions`` reports no job and no change has come for QUIET seconds). Nothing polls the
page while it redraws (the script reads a few numbers every 0.1 s), so the measurement
leaves the two cores to the browser and the server. Five presses per tab, one user.

This machine's speed drifts between runs (the same code has timed up to 45% apart), so the
script also times, before and after the presses, a plain scipy ``solve_ivp`` baseline: what
the time-histories tab would cost computed the plain way (the default state's two models,
10 orbits with drag, DOP853 at ``tethermodel.simulate``'s tolerances). Each median is
printed also in units of that baseline.
With ``--spin N``, N processes keep a core busy each meanwhile (unrelated load on the host);
with ``--against REV`` a server of commit REV is measured first, in the same run.
Run: .venv/bin/python bench/dashboard.py [tab name filter] [--spin N] [--against REV]
"""

from __future__ import annotations

import contextlib
import json
import math
import statistics
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.conftest import CHROMIUM, CHROMIUM_FLAGS  # noqa: E402
from tests.serving import AGAINST_HELP, against, running_server  # noqa: E402
from tests.test_server import FINGERPRINT, nudge_slider  # noqa: E402

SLIDERS = ("eps_m", "eps_L", "e", "H")
QUIET = 1.0  # [s] without a further change after which a redraw counts as complete
TARGET = 0.3  # [s] release to first paint, every tab (issue 19)
IDLE_POLLS = 5  # polls 0.1 s apart with no server job before a redraw counts as complete

# window.__key: time stamp of the last keydown [ms]; window.__n: changes to plot data, axis
# ranges or text since; window.__done, window.__first: when the last and the first of them
# have been painted [ms]; window.__plot: when the first change of a plot's data has (a text
# pane of another view, such as the sidebar's mission card, may change first)
RECORDER = """() => {
  window.__key = null; window.__n = 0; window.__done = null; window.__first = null;
  window.__plot = null;
  if (!window.__recording) {
    window.__recording = true;
    document.addEventListener('keydown', (ev) => {
      window.__key = ev.timeStamp; window.__n = 0; window.__done = null;
      window.__first = null; window.__plot = null;
    }, true);
    const drawn = (ev) => {
      const m = ev.model;
      if (!m) return false;
      if (m.type === 'ColumnDataSource') return true;
      if ((ev.attr === 'start' || ev.attr === 'end') && m.type.includes('Range')) return true;
      return ev.attr === 'text' && m.type.includes('markup');
    };
    for (const doc of Bokeh.documents) doc.on_change((ev) => {
      if (window.__key === null || !drawn(ev)) return;
      window.__n += 1;
      const data = ev.model.type === 'ColumnDataSource';
      requestAnimationFrame(() => requestAnimationFrame(() => setTimeout(() => {
        window.__done = performance.now();
        if (window.__first === null) window.__first = window.__done;
        if (data && window.__plot === null) window.__plot = window.__done;
      })));
    });
  }
}"""
STATE = ("() => [window.__n, window.__done, performance.now(), window.__key, window.__first, "
         "window.__plot]")


def _jobs(url: str) -> int:
    """The server's redraw jobs queued or running (``/sessions``)."""
    with urllib.request.urlopen(url.rstrip("/") + "/sessions", timeout=10) as r:
        return json.load(r)["jobs"]


def redraw_time(page, url: str, timeout: float = 180.0) -> tuple[float, float, float]:
    """Seconds from the last key press to the end of the paint of the first change it
    caused (the first stage), to that of its first change of a plot's data, and to that of
    the last change (every refinement: once the server has no job left and QUIET seconds
    have passed without a further change)."""
    deadline = time.perf_counter() + timeout
    seen, first, idle = -1, None, 0
    while time.perf_counter() < deadline:
        n, done, now, key, painted, plot = page.evaluate(STATE)
        if painted is not None and first is None:
            first = (painted - key) / 1000
        # (idle on IDLE_POLLS polls running: between two stages the server has no job
        # for the moment it takes to apply one and queue the next)
        idle = idle + 1 if not _jobs(url) else 0
        if first is not None and n == seen and now - done > 1000 * QUIET and idle >= IDLE_POLLS:
            return first, (plot - key) / 1000 if plot else math.inf, (done - key) / 1000
        seen = n if done is not None else -1
        page.wait_for_timeout(100)
    raise TimeoutError("the page did not redraw")


def baseline() -> float:
    """Seconds of solve_ivp for the default time-histories tab (best of 3)."""
    import tethermodel as tm
    from app.state import DashboardState

    s = DashboardState()
    m = s.mission()
    ts = []
    for _ in range(3):
        t = time.perf_counter()
        for model in s.models:
            tm.simulate(m.params(), s.orbits, model=model, drag=m.drag(),
                        points_per_orbit=100)
        ts.append(time.perf_counter() - t)
    return min(ts)


def measure(page, url: str, tab: str, slider: int, presses: int = 5) -> list[tuple]:
    """(first paint, first plot painted, every refinement painted) [s] of ``presses``
    releases of ``slider`` on ``tab``, shown and drawn in full first."""
    page.locator(".bk-tab", has_text=tab).first.click()
    deadline = time.time() + 180
    page.wait_for_timeout(1000)
    idle = 0
    while idle < IDLE_POLLS and time.time() < deadline:  # the tab drawn in full
        idle = idle + 1 if not _jobs(url) else 0
        page.wait_for_timeout(100)
    out = []
    for _ in range(presses):
        page.evaluate(RECORDER)
        nudge_slider(page, slider)
        try:
            out.append(redraw_time(page, url))
        except TimeoutError:  # (printed as not drawn in full: inf)
            n, done, now, key, painted, plot = page.evaluate(STATE)
            out.append(((painted - key) / 1000 if painted else math.inf,
                        (plot - key) / 1000 if plot else math.inf, math.inf))
            break
    return out


@contextlib.contextmanager
def spinning(n: int):
    """``n`` processes that keep a core busy each (unrelated load on the host), stopped on
    exit."""
    import subprocess

    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def main() -> None:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("only", nargs="?", default="", help="tabs whose name holds this text")
    ap.add_argument("--spin", type=int, default=0,
                    help="this many processes keep a core busy each meanwhile (unrelated load)")
    ap.add_argument("--against", metavar="REV", help=AGAINST_HELP)
    a = ap.parse_args()
    against(a.against, lambda env: _measure(a, env))


def _measure(a, env: dict) -> None:
    from playwright.sync_api import sync_playwright

    base = baseline()
    print(f"solve_ivp baseline (the histories tab computed the plain way): {base:.3f} s")
    with running_server(env=env) as url, spinning(a.spin):
        if a.spin:
            print(f"(with {a.spin} busy processes beside the server)", flush=True)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url + "/")
            page.wait_for_function(FINGERPRINT, timeout=60_000)
            # sliders: 0 mass ratio, 1 length ratio, 2 eccentricity, 3 scale height; the map
            # moves its marker on eps_m and is recomputed on e
            for tab, slider in (("Time histories", 0), ("Time histories", 2), ("Eigenmodes", 0),
                                ("Bifurcation (Fig. 1)", 0), ("Bifurcation (Fig. 1)", 3),
                                ("Parameter map (Fig. 2)", 0), ("Parameter map (Fig. 2)", 2),
                                ("Drag", 3), ("Beyond the Note", 0), ("Beyond the Note", 3)):
                if a.only not in tab:
                    continue
                runs = measure(page, url, tab, slider)
                name = f"{tab} [{SLIDERS[slider]}]"
                first, plot, full = ([r[k] for r in runs] for k in (0, 1, 2))
                med = statistics.median(first)
                print(f"{name:34s} release -> first paint: median {med:.3f} s "
                      f"({med / base:.2f} x baseline), max {max(first):.3f} s (target "
                      f"{TARGET} s); first plot painted: median {statistics.median(plot):.3f}"
                      f" s, max {max(plot):.3f} s; every refinement painted: median "
                      f"{statistics.median(full):.2f} s, max {max(full):.2f} s", flush=True)
            browser.close()
    print(f"solve_ivp baseline after the presses: {baseline():.3f} s")


if __name__ == "__main__":
    main()
