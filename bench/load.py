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

After the releases, it prints how long after the last one every session's view was drawn
in full (no job left on the server: the catch-up). With ``--start`` the users release from
the tab's first paint on (the start of use) instead of after it is drawn in full.

With ``--beside TAB`` one more user releases on TAB meanwhile, its latencies printed apart
(fairness: does one tab's load delay another's first paint?). With ``--early`` (fig1 and
map) the first user stops releasing halfway while the others go on: printed is how long
after its last release its own view showed the finest stage (every Fig. 1 title "200 e x
...", every map title "50 x 50 grid"; the titles change with their data, in one push), and
whether the others were still releasing then (the catch-up under others' load). With
``--against REV`` the same runs on a server of commit REV first (a git worktree first on
the path, this environment), so that the two are measured in one run on one machine.

Run: .venv/bin/python bench/load.py [--users 1 5 10 20] [--seconds 12] [--tabs map fig1]
     [--beside histories] [--start] [--early] [--against REV]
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

from tests.serving import AGAINST_HELP, TABS, User, against, running_server  # noqa: E402

SECRET = os.environ.get("BOKEH_SECRET_KEY") or secrets.token_urlsafe(32)
WAIT = 10.0  # [s] a release without data by then counts as lost
CATCH_UP = 900.0  # [s] the longest wait for every view to be drawn in full after the run
# (--early) a title of the finest stage, and the titles that state a stage, per tab
FINEST = {"fig1": ("200 e x", " e x "), "map": ("50 x 50 grid", " grid")}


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


def run(url: str, n: int, tab: str, seconds: float, beside: str | None = None,
        start: bool = False, early: bool = False) -> tuple[list[float], int, list[float]]:
    """n users on ``tab`` releasing for ``seconds`` (and, with ``beside``, one more user on
    that tab), from when the tab is drawn in full or, with ``start``, from its first paint
    (the start of use); (latencies [s], releases lost, the user beside's latencies [s]).
    Prints when the tab was drawn in full, and how long after the last release every
    session's view was (the catch-up: no job left on the server)."""
    users, _ = open_users(url, n + bool(beside))
    tabs = [tab] * n + ([beside] if beside else [])
    t0 = time.perf_counter()
    shows = [threading.Thread(target=u.show, args=(t,)) for u, t in zip(users, tabs,
                                                                         strict=True)]
    for t in shows:
        t.start()
    for t in shows:
        t.join()
    shown = time.perf_counter() - t0
    if not start:
        full = _idle(url, 120)
        print(f"{n:2d} users, {tab:9s}: the tab, opened by all at once, showed plots after "
              f"{shown:.2f} s and was drawn in full (every refinement) "
              + (f"after {time.perf_counter() - t0:.2f} s" if full else "not within 120 s"),
              flush=True)
        time.sleep(1.0)
    stop = time.time() + seconds
    stops = [stop - (seconds / 2 if early and i == 0 else 0) for i in range(len(users))]

    def act(u: User, seed: int, shown: str) -> None:
        rng = random.Random(seed)
        time.sleep(rng.uniform(0, 1))
        while time.time() < stops[seed]:
            u.release(shown, rng)
            time.sleep(rng.uniform(0.8, 1.2))
        u._ready.wait(WAIT)
        if early and seed == 0:
            _finest(u, tab, stop)

    threads = [threading.Thread(target=act, args=(u, i, t))
               for i, (u, t) in enumerate(zip(users, tabs, strict=True))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    last = max((u.last_release for u in users if u.last_release == u.last_release),
               default=time.perf_counter())
    caught = _idle(url, CATCH_UP)
    print(f"{n:2d} users, {tab:9s}: every view drawn in full (no job left) "
          + (f"{time.perf_counter() - last:.1f} s after the last release" if caught
             else f"not within {CATCH_UP:.0f} s of the last release"), flush=True)
    out = [x for u in users[:n] for x in u.latencies]
    lost = sum(len(u._sent) for u in users)
    for u in users:
        u.close()
    return out, lost, users[n].latencies if beside else []


def _finest(u: User, tab: str, others_stop: float) -> None:
    """(--early) Wait until every title of ``tab`` in u's document that states a stage
    states the finest one, and print how long after u's last release that was."""
    finest, stated = FINEST[tab]
    deadline = time.time() + CATCH_UP
    while time.time() < deadline:
        titles = [t for t in (" ".join(str(m.title.text).split()) for m in u._models("figure"))
                  if stated in t]  # (titles are wrapped)
        if titles and all(finest in t for t in titles):
            print(f"   one user stopped halfway: its view showed the finest stage "
                  f"{time.perf_counter() - u.last_release:.1f} s after its last release, "
                  + ("while the others still released" if time.time() < others_stop else
                     "after the others had stopped"), flush=True)
            return
        time.sleep(0.1)
    print(f"   one user stopped halfway: its view did not show the finest stage within "
          f"{CATCH_UP:.0f} s", flush=True)


def _idle(url: str, limit: float) -> bool:
    """Wait until the server has no redraw job (five polls 0.1 s apart without one: between
    two stages there is none for a moment), at most ``limit`` [s]; whether it got there."""
    deadline, idle = time.time() + limit, 0
    while time.time() < deadline and idle < 5:
        idle = idle + 1 if not _jobs(url) else 0
        time.sleep(0.1)
    return idle >= 5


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
    ap.add_argument("--beside", choices=list(TABS),
                    help="one more user on this tab, its latencies printed apart (fairness: "
                         "e.g. --tabs lumped --beside histories)")
    ap.add_argument("--url", help="a running server's URL (started with BOKEH_SECRET_KEY set "
                                  "as here; default: start one)")
    ap.add_argument("--start", action="store_true",
                    help="release from the tab's first paint on (the start of use), not "
                         "after it is drawn in full")
    ap.add_argument("--early", action="store_true",
                    help="(fig1, map) the first user stops halfway; print when its view "
                         "showed the finest stage while the others went on")
    ap.add_argument("--against", metavar="REV", help=AGAINST_HELP)
    a = ap.parse_args()
    against(a.against, lambda env: _measure(a, None if env else a.url, env))


def _measure(a, url: str | None, env: dict) -> None:
    """Every measurement of the options ``a`` on the server at ``url`` (or one started
    with the environment ``env``)."""
    with contextlib.nullcontext(url) if url else running_server(
            env={"BOKEH_SECRET_KEY": SECRET, **env}) as url:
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
                lat, lost, beside = run(url, n, tab, a.seconds, a.beside, a.start,
                                        a.early and tab in FINEST)
                print(f"{n:2d} users, {tab:9s}: release -> data {_stats(lat)} ({lost} "
                      f"without data)", flush=True)
                if a.beside:
                    print(f"   one user beside them on {a.beside}: release -> data "
                          f"{_stats(beside)}", flush=True)


def _stats(lat: list[float]) -> str:
    return (f"p50 {_q(lat, 0.5):.3f} s, p95 {_q(lat, 0.95):.3f} s, max "
            f"{max(lat, default=float('nan')):.3f} s ({len(lat)} releases)")


if __name__ == "__main__":
    main()
