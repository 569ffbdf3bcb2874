import pytest

import tethermodel as tm

# The Note's typical system (Sec. II): m2/m1 = 0.5, L2/L1 = 0.05, L1 = 95 km at p ~ 6600 km.
LAM = 95.0 / 6600.0


@pytest.fixture
def typical():
    return tm.Params(eps_m=0.5, eps_L=0.05, e=0.01, lam=LAM)


CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def server_url():
    """``tether-dashboard`` started as a subprocess on a free port (the installed command)."""
    import shutil
    import subprocess
    import sys
    import tempfile
    import time
    import urllib.request
    from pathlib import Path

    exe = Path(sys.executable).parent / "tether-dashboard"
    exe = str(exe) if exe.exists() else shutil.which("tether-dashboard")
    port = _free_port()
    # the server's log goes to a file: an unread pipe would fill and block the server
    log = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen([exe, "--port", str(port), "--address", "127.0.0.1"],
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 120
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
    finally:  # also when the generator is closed (bench/dashboard.py uses it directly)
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        log.seek(0)
        tail = log.read()[-4000:]
        log.close()
        if "Traceback" in tail:
            print("tether-dashboard log (tail):\n" + tail)


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        yield b
        b.close()
