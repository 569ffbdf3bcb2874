"""Many users on one dashboard server: release-to-data latency per tab, and session opening.

Starts ``tether-dashboard`` on a free port (with a secret known here, so that the simulated
users can sign their session ids) and simulates users speaking the Bokeh protocol through
``bokeh.client`` (no browsers: the two cores stay with the server). Each user holds one
session in a thread of its own, shows one tab, waits until it is drawn in full (every
refinement of every session done: the server's ``/sessions`` reports no job; the time
that took is printed, the tab's opening cost) and then releases a slider about once a second
(0.8-1.2 s apart, a random value on the slider's grid, so the users rarely share a cached
result); the latency of a release is the time from sending it to the arrival of the first
new plot data (a ColumnDataSource change), i.e. the server's time plus the loopback; a
release superseded by a newer one before its data came counts until the newer one's data
arrive (the user sees up-to-date plots only then).

For 1, 5, 10 and 20 users (``--users``) and each tab it prints p50 / p95 / max and how many
releases got no data within the run. Session opening: N users connect at once; printed is
the time until the last one holds its document.

Run: .venv/bin/python bench/load.py [--users 1 5 10 20] [--seconds 12] [--tabs map fig1]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import secrets
import sys
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.serving import TABS, User, running_server  # noqa: E402

SECRET = os.environ.get("BOKEH_SECRET_KEY") or secrets.token_urlsafe(32)
WAIT = 10.0  # [s] a release without data by then counts as lost


def open_users(url: str, n: int) -> tuple[list[User], float]:
    """n users connecting at once; (users, seconds until the last holds its document).
    Each user's ``plots_time`` is when its first plot arrived (the plots are built once the
    page has connected)."""
    users = [User(url, SECRET) for _ in range(n)]
    t0 = time.perf_counter()
    threads = [threading.Thread(target=u.open) for u in users]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return users, time.perf_counter() - t0


def run(url: str, n: int, tab: str, seconds: float) -> tuple[list[float], int]:
    """n users on ``tab`` releasing for ``seconds``; (latencies [s], releases lost)."""
    users, _ = open_users(url, n)
    t0 = time.perf_counter()
    shows = [threading.Thread(target=u.show, args=(tab,)) for u in users]
    for t in shows:
        t.start()
    for t in shows:
        t.join()
    shown = time.perf_counter() - t0
    deadline = time.time() + 120
    idle = 0  # (5 polls without a job: between two stages there is none for a moment)
    while time.time() < deadline and idle < 5:  # every refinement of every session
        idle = idle + 1 if not _jobs(url) else 0
        time.sleep(0.1)
    print(f"{n:2d} users, {tab:9s}: the tab, opened by all at once, showed plots after "
          f"{shown:.2f} s and was drawn in full (every refinement) after "
          f"{time.perf_counter() - t0:.2f} s", flush=True)
    time.sleep(1.0)
    stop = time.time() + seconds

    def act(u: User, seed: int) -> None:
        rng = random.Random(seed)
        time.sleep(rng.uniform(0, 1))
        while time.time() < stop:
            u.release(tab, rng)
            time.sleep(rng.uniform(0.8, 1.2))
        u._ready.wait(WAIT)

    threads = [threading.Thread(target=act, args=(u, i)) for i, u in enumerate(users)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    out = [x for u in users for x in u.latencies]
    lost = sum(len(u._sent) for u in users)
    for u in users:
        u.close()
    return out, lost


def _jobs(url: str) -> int:
    """The server's redraw jobs queued or running (``/sessions``)."""
    with urllib.request.urlopen(url.rstrip("/") + "/sessions", timeout=10) as r:
        return json.load(r).get("jobs", 0)  # (a server before it reported none)


def _q(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--users", type=int, nargs="+", default=[1, 5, 10, 20])
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--tabs", nargs="+", default=list(TABS), choices=list(TABS))
    ap.add_argument("--url", help="a running server's URL (started with BOKEH_SECRET_KEY set "
                                  "as here; default: start one)")
    a = ap.parse_args()
    with contextlib.nullcontext(a.url) if a.url else running_server(
            env={"BOKEH_SECRET_KEY": SECRET}) as url:
        warm, _ = open_users(url, 1)
        warm[0].close()
        for n in sorted(set(a.users)):
            users, t = open_users(url, n)
            deadline = time.time() + 60
            while time.time() < deadline and any(u.plots_time != u.plots_time for u in users):
                time.sleep(0.05)
            print(f"{n:2d} users: opening {n} sessions at once took {t:.2f} s, the last "
                  f"one's first plot came at {max(u.plots_time for u in users):.2f} s",
                  flush=True)
            for u in users:
                u.close()
            for tab in a.tabs:
                lat, lost = run(url, n, tab, a.seconds)
                print(f"{n:2d} users, {tab:9s}: release -> data p50 {_q(lat, 0.5):.3f} s, "
                      f"p95 {_q(lat, 0.95):.3f} s, max {max(lat, default=float('nan')):.3f} s"
                      f" ({len(lat)} releases, {lost} without data)", flush=True)


if __name__ == "__main__":
    main()
