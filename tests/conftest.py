import pytest

import tethermodel as tm

# The Note's typical system (Sec. II): m2/m1 = 0.5, L2/L1 = 0.05, L1 = 95 km at p ~ 6600 km.
LAM = 95.0 / 6600.0


@pytest.fixture
def typical():
    return tm.Params(eps_m=0.5, eps_L=0.05, e=0.01, lam=LAM)
