"""Start ``tether-dashboard`` for tests and benchmarks (a plain context manager)."""

from __future__ import annotations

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
def running_server(*args: str, env: dict | None = None, startup: float = 120
                   ) -> Iterator[str]:
    """``tether-dashboard`` (the installed command) on 127.0.0.1 and a free port, as a
    subprocess, until the block ends; yields its URL.

    Parameters
    ----------
    *args : str
        More options of the command.
    env : dict, optional
        Environment variables added to this process's.
    startup : float
        Seconds to wait for ``/liveness`` [s].
    """
    exe = Path(sys.executable).parent / "tether-dashboard"
    exe = str(exe) if exe.exists() else shutil.which("tether-dashboard")
    port = free_port()
    # the server's log goes to a file: an unread pipe would fill and block the server
    log = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen([exe, "--port", str(port), "--address", "127.0.0.1", *args],
                            stdout=log, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, **(env or {})})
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
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.seek(0)
        tail = log.read()[-4000:]
        log.close()
        if "Traceback" in tail or "Warning" in tail:
            print("tether-dashboard log (tail):\n" + tail)
