"""The server's memory over many session cycles: flat, or growing per session?

Starts ``tether-dashboard`` on a free port (with a secret known here, so that the client can
sign its session ids) and repeats two cycles: a websocket session (``bokeh.client`` pulls
a page's document, as a browser does when it opens the page, and closes it) and a page
request (an HTTP GET of the page, whose session is never connected and is destroyed when
unused). After every ``--every`` cycles it waits until the server holds no dashboard
state (``/sessions``; Bokeh destroys a closed session within 4 s) and reads the server's
resident memory (VmRSS of its process). It prints the memory at each sample and the slope
of a least-squares line through the samples after the first fifth of the run (the first
sessions fill caches and the allocator's pools) [kB per cycle], with its standard error;
a leak of a session's state (its views and plots: about 2 MB) would show as a slope of that
size.

Run: .venv/bin/python bench/memory.py [--cycles 1000] [--every 100]
"""

from __future__ import annotations

import argparse
import json
import os
import secrets
import sys
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from tests.serving import pull_signed, running_server  # noqa: E402

SECRET = os.environ.get("BOKEH_SECRET_KEY") or secrets.token_urlsafe(32)


def server_pid(port: int) -> int:
    """The process serving ``port`` (the tether-dashboard started here)."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                argv = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(a.endswith(b"tether-dashboard") for a in argv) and str(port).encode() in argv:
                return int(entry.name)
    raise RuntimeError(f"no tether-dashboard process on port {port}")


def rss_kb(pid: int) -> int:
    """Resident memory of process ``pid`` [kB]."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS")


def settled(url: str, timeout: float = 60) -> int:
    """Wait until the server holds no dashboard state; the states left (0 unless timed out)."""
    deadline = time.time() + timeout
    while True:
        with urllib.request.urlopen(url + "/sessions", timeout=30) as r:
            states = json.load(r)["states"]
        if states == 0 or time.time() > deadline:
            return states
        time.sleep(0.5)


def cycle(url: str) -> None:
    """One websocket session opened and closed, then one page request."""
    session = pull_signed(url, SECRET)
    session.close()
    with urllib.request.urlopen(url + "/", timeout=60) as r:
        r.read()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--every", type=int, default=100)
    a = ap.parse_args()
    with running_server(env={"BOKEH_SECRET_KEY": SECRET}) as url:
        pid = server_pid(int(url.rsplit(":", 1)[1]))
        done, xs, ys = 0, [], []
        t0 = time.perf_counter()
        print("cycles  RSS [MB]  states left  elapsed [s]")
        while done < a.cycles:
            for _ in range(a.every):
                cycle(url)
            done += a.every
            left = settled(url)
            xs.append(done)
            ys.append(rss_kb(pid))
            print(f"{done:6d}  {ys[-1] / 1024:8.1f}  {left:11d}  {time.perf_counter() - t0:11.0f}",
                  flush=True)
    x, y = np.array(xs, float), np.array(ys, float)
    keep = x > a.cycles / 5
    if keep.sum() < 3:
        print("too few samples for a slope (use more cycles or a smaller --every)")
        return
    (slope, icpt), cov = np.polyfit(x[keep], y[keep], 1, cov=True)
    print(f"slope over cycles {int(x[keep][0])}-{int(x[-1])}: {slope:.2f} +- "
          f"{np.sqrt(cov[0, 0]):.2f} kB per cycle (a session and a page request)")


if __name__ == "__main__":
    main()
