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


@pytest.fixture(scope="session")
def server_url():
    """``tether-dashboard`` started as a subprocess on a free port (the installed command),
    its report button's figures at the coarse stage (what the report test holds of the
    report does not depend on its resolution, and the fine one costs minutes)."""
    from tests.serving import running_server

    with running_server("--report-resolution", "coarse") as url:
        yield url


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        yield b
        b.close()
