"""Start ``tether-dashboard`` for tests and benchmarks (a plain context manager)."""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import os
import random
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """A temporary git worktree of commit ``rev`` of this repository, removed afterwards
    (a bench's baseline: a server run with ``PYTHONPATH`` set to it imports that code)."""
    root = Path(__file__).resolve().parents[1]
    where = Path(tempfile.mkdtemp(prefix="tree-")) / "tree"
    subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", "-q", str(where),
                    rev], check=True)
    try:
        yield where
    finally:
        subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(where)],
                       check=False)
        shutil.rmtree(where.parent, ignore_errors=True)


AGAINST_HELP = ("also measure a server of commit REV (a worktree of this repository first on "
                "the path, this environment), before this tree's, in one run")


def against(rev: str | None, measure) -> None:
    """A bench's measurement ``measure(env)`` on a server of commit ``rev`` (if given; env
    puts its worktree first on the path), then on this tree (env empty)."""
    if rev:
        with worktree(rev) as tree:
            print(f"== {rev} ({tree})", flush=True)
            measure({"PYTHONPATH": str(tree)})
        print("== this tree", flush=True)
    measure({})


@contextlib.contextmanager
def running_server(*args: str, env: dict | None = None, startup: float = 360,
                   log_path: Path | None = None) -> Iterator[str]:
    """``tether-dashboard`` (the installed command) on 127.0.0.1 and a free port, as a
    subprocess, until the block ends; yields its URL.

    Parameters
    ----------
    *args : str
        More options of the command.
    env : dict, optional
        Environment variables added to this process's.
    startup : float
        Seconds to wait for ``/liveness`` [s] (on a fresh checkout the server compiles
        every kernel first: two minutes here).
    log_path : Path, optional
        File for the server's output (default: a temporary file, its tail printed when it
        holds a traceback or a warning, and raised with the exit code when the server
        ended before the block did).
    """
    exe = Path(sys.executable).parent / "tether-dashboard"
    exe = str(exe) if exe.exists() else shutil.which("tether-dashboard")
    port = free_port()
    # the server's log goes to a file: an unread pipe would fill and block the server
    log = open(log_path, "w+") if log_path else tempfile.TemporaryFile(mode="w+")  # noqa: SIM115
    proc = subprocess.Popen([exe, "--port", str(port), "--address", "127.0.0.1", *args],
                            stdout=log, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONFAULTHANDLER": "1", **(env or {})})
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + startup
    while True:
        try:
            with urllib.request.urlopen(url + "/liveness", timeout=2) as r:
                if r.status == 200:
                    break
        except OSError:
            if proc.poll() is not None or time.time() > deadline:
                proc.kill()
                proc.wait()
                log.seek(0)
                raise RuntimeError("tether-dashboard did not start:\n" + log.read()) from None
            time.sleep(0.5)
    try:
        yield url
    finally:
        died = proc.poll()  # None while it serves: a code here means it ended on its own
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.seek(0)
        text = log.read()
        tail = text[-4000:]
        log.close()
        if died is not None:  # an error, with what it printed last: a crash's report whole
            # (faulthandler's begins with the crashing thread's innermost frames; the last
            # 4000 characters held only the other threads', CI at 9daa7fb)
            crash = text.rfind("Fatal Python error")
            report = text[crash:] if crash >= 0 else tail
            raise RuntimeError(f"tether-dashboard ended on its own (exit code {died}):\n"
                               + report)
        if "Traceback" in tail or "Warning" in tail:
            print("tether-dashboard log (tail):\n" + tail)


def pull_signed(url: str, secret: str, query: str = "", io_loop=None):
    """A ``bokeh.client`` session on the server at ``url`` (started with
    ``BOKEH_SECRET_KEY=secret``), as a page with the URL query ``query`` would open: its id
    and token signed with ``secret`` (Bokeh's own client signs with the settings it read
    at import), the document pulled."""
    import panel.models  # noqa: F401 - the page's model types, for the client
    from bokeh.client.session import ClientSession
    from bokeh.client.util import websocket_url_for_server_url
    from bokeh.util.token import generate_jwt_token, generate_session_id

    if io_loop is None and _loop_running():
        # a loop already runs in this thread (Playwright's sync API keeps one for the
        # test session): the client's own loop runs in a thread of its own
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            return pool.submit(pull_signed, url, secret, query).result()
    key = secret.encode()

    class Signed(ClientSession):
        @property
        def token(self) -> str:
            return generate_jwt_token(self.id, secret_key=key, signed=True)

    ws = websocket_url_for_server_url(url) + (f"?{query}" if query else "")
    session = Signed(session_id=generate_session_id(secret_key=key, signed=True),
                     websocket_url=ws, io_loop=io_loop)
    session.pull()
    return session


def _loop_running() -> bool:
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return False
    return True


# tab -> (index of the tab, the slider's title prefix, its grid: lo, hi, step)
TABS = {"histories": (0, "mass ratio", (0.05, 2.0, 0.01)),
        "modes": (1, "mass ratio", (0.05, 2.0, 0.01)),
        "fig1": (2, "mass ratio", (0.05, 2.0, 0.01)),
        "map": (3, "eccentricity", (0.0, 0.1, 0.001)),
        "drag": (4, "scale height", (3.0, 30.0, 0.5)),
        "lumped": (5, "mass ratio", (0.05, 2.0, 0.01))}


class User:
    """One simulated user of the server at ``url`` (started with
    ``BOKEH_SECRET_KEY=secret``): a Bokeh client session of a page with the URL query
    ``query``, on its own IO loop and thread; it shows tabs, releases sliders and records
    each release's latency (the time until new plot data arrive)."""

    def __init__(self, url: str, secret: str, query: str = ""):
        self.url, self.secret, self.query = url, secret, query
        self.latencies: list[float] = []
        self._sent: list[float] = []  # releases still without data (send times)
        self.last_release = float("nan")  # when the last release was sent [perf_counter s]
        self._ready = threading.Event()
        self.open_time = float("nan")
        self.plots_time = float("nan")
        self._t0 = 0.0

    def open(self) -> None:
        from bokeh.document.events import MessageSentEvent
        from bokeh.events import DocumentReady
        from tornado.ioloop import IOLoop

        t0 = self._t0 = time.perf_counter()
        self.loop = IOLoop()
        self.session = pull_signed(self.url, self.secret, self.query, io_loop=self.loop)
        self.open_time = time.perf_counter() - t0
        self.doc = self.session.document
        self.doc.on_change(self._changed)
        # as a browser does once it has rendered the page (Panel holds some events until)
        ready = MessageSentEvent(self.doc, "bokeh_event", DocumentReady())
        self.loop.add_callback(lambda: self.doc.callbacks.trigger_on_change(ready))
        # the connection reads messages only inside its own loop_until (it stops the loop
        # when done): this one runs until the session closes
        self.thread = threading.Thread(target=self.session._loop_until_closed,
                                       daemon=True)
        self.thread.start()

    def _changed(self, event) -> None:
        model = getattr(event, "model", None)
        if self.plots_time != self.plots_time and self._models("ColumnDataSource"):
            self.plots_time = time.perf_counter() - self._t0  # the first plot arrived
        if not self._sent or model is None or type(model).__name__ != "ColumnDataSource":
            return
        now = time.perf_counter()  # a release superseded by a newer one waits for its data
        self.latencies += [now - t for t in self._sent]
        self._sent = []
        self._ready.set()

    def _models(self, kind: str) -> list:
        return [m for m in self.doc.models if type(m).__name__ == kind]

    def show(self, tab: str) -> float:
        """Switch to ``tab`` and wait for its plots; the seconds that took."""
        index = TABS[tab][0]
        tabs = self._models("Tabs")[0]
        before = {m.id for m in self._models("figure")} if index else set()
        t0 = time.perf_counter()
        if index:
            self.loop.add_callback(lambda: setattr(tabs, "active", index))
        deadline = time.time() + 60
        while time.time() < deadline:  # the tab's figures are built when it is shown
            time.sleep(0.1)
            if {m.id for m in self._models("figure")} - before:
                break
        return time.perf_counter() - t0

    def release(self, tab: str, rng: random.Random) -> None:
        """Set the tab's slider to a random grid value (value and value_throttled)."""
        _, title, (lo, hi, step) = TABS[tab]
        slider = next(m for m in self._models("Slider") if str(m.title).startswith(title))
        value = slider.value
        while value == slider.value:
            value = round(lo + step * rng.randrange(int(round((hi - lo) / step)) + 1), 6)
        self._ready.clear()

        def send():
            self._sent.append(time.perf_counter())
            self.last_release = self._sent[-1]
            slider.value = value
            slider.set_from_json("value_throttled", value)  # readonly in Python

        self.loop.add_callback(send)

    def on_loop(self, fn):
        """``fn()`` run on the session's loop, between two of the server's messages (the
        document as a page shows it), and its result."""
        done = concurrent.futures.Future()

        def call():
            try:
                done.set_result(fn())
            except Exception as exc:  # (raised in the caller)
                done.set_exception(exc)

        self.loop.add_callback(call)
        return done.result(timeout=60)

    def close(self) -> None:
        self.loop.add_callback(self.session.close)
        self.loop.add_callback(self.loop.stop)
        self.thread.join(timeout=10)
