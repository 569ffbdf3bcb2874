"""Start ``tether-dashboard`` for tests and benchmarks (a plain context manager)."""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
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
        holds a traceback or a warning).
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
        tail = log.read()[-4000:]
        log.close()
        if died is not None:  # an error, with what it printed last (a segfault's traceback)
            raise RuntimeError(f"tether-dashboard ended on its own (exit code {died}):\n" + tail)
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
