"""Dashboard state: every control as a param Parameter (no Panel import here)."""

from __future__ import annotations

import ast
import json
import weakref

import param

import tethermodel as tm
from tethermodel.atmosphere import NRLMSIS, USSA1976, Exponential

OVERLAYS = ("eq5", "eq12", "eq13", "eq13-D12", "corrected")
# URL query name of every control (the contract of design-review links)
QUERY = {"eps_m": "eps_m", "eps_L": "eps_L", "e": "e", "H": "H", "models": "models",
         "drag": "drag", "atmosphere": "atmosphere", "probe_altitude": "probe_altitude",
         "orbits": "orbits", "overlays": "overlays", "alpha1_0": "alpha1_0",
         "alpha2_0": "alpha2_0", "strobe_orbits": "strobe_orbits"}


def make_mission(eps_m: float, eps_L: float, e: float, H: float, atmosphere: str,
                 probe_altitude: float) -> tm.Mission:
    """Mission from plain control values (H and probe_altitude in km; tether 100 km)."""
    atm = {"ussa1976": USSA1976(), "nrlmsis": NRLMSIS()}.get(atmosphere) \
        or Exponential(H=H * 1e3)
    return tm.Mission(eps_m=eps_m, eps_L=eps_L, e=e, perigee_altitude=(probe_altitude + 100) * 1e3,
                      atmosphere=atm)


# every DashboardState not yet garbage-collected: one per open session (the server's
# /sessions endpoint reports it, and tests check that closed sessions free theirs)
LIVE_STATES: weakref.WeakSet = weakref.WeakSet()


class DashboardState(param.Parameterized):
    """What the user has chosen; defaults are the Note's typical mission (Sec. II)."""

    eps_m = param.Number(0.5, bounds=(0.05, 2.0), step=0.01, label="mass ratio eps_m",
                         doc="Probe mass ratio m2/m1 [-]")
    eps_L = param.Number(0.02, bounds=(0.005, 0.5), step=0.005, label="length ratio eps_L",
                         doc="Length ratio L2/L1 [-]")
    e = param.Number(0.005, bounds=(0.0, 0.1), step=0.001, label="eccentricity e",
                     doc="Orbiter eccentricity [-]")
    H = param.Number(10.0, bounds=(3.0, 30.0), step=0.5, label="scale height H [km]",
                     doc="Scale height of the exponential atmosphere [km]")
    models = param.ListSelector(default=["note", "tidal"], objects=["note", "tidal", "exact"],
                                doc="Nonlinear models drawn side by side")
    drag = param.Boolean(True, doc="Atmospheric drag on tether and probes")
    atmosphere = param.Selector(default="exponential",
                                objects=["exponential", "ussa1976", "nrlmsis"])
    probe_altitude = param.Number(130.0, bounds=(90.0, 200.0), step=1.0,
                                  label="lower probe perigee altitude [km]")
    orbits = param.Integer(10, bounds=(1, 50), label="orbits shown")
    overlays = param.ListSelector(default=["corrected"], objects=list(OVERLAYS),
                                  doc="Linear Eq. (5) and analytic approximations")
    alpha1_0 = param.Number(0.0, bounds=(-30.0, 30.0), step=0.5, label="alpha1(0) [deg]")
    alpha2_0 = param.Number(0.0, bounds=(-30.0, 30.0), step=0.5, label="alpha2(0) [deg]")
    strobe_orbits = param.Integer(60, bounds=(10, 300), label="perigee passes (Fig. 1)")

    def __init__(self, **params):
        super().__init__(**params)
        LIVE_STATES.add(self)

    def mission(self) -> tm.Mission:
        """The Mission of the current controls (total tether 100 km, Note Sec. II)."""
        return make_mission(self.eps_m, self.eps_L, self.e, self.H, self.atmosphere,
                            self.probe_altitude)

    def params(self) -> tm.Params:
        """Dimensionless parameters (with lam) of the current controls."""
        return self.mission().params()

    @property
    def primary_model(self) -> str:
        """The model of the single-model views (Fig. 1, Fig. 2): the first one selected."""
        return self.models[0] if self.models else "note"

    def report_values(self) -> dict:
        """The controls the review report takes (:func:`app.report.report`)."""
        return {"eps_m": self.eps_m, "eps_L": self.eps_L, "e": self.e, "H": self.H,
                "atmosphere": self.atmosphere, "probe_altitude": self.probe_altitude,
                "strobe_orbits": self.strobe_orbits}

    def apply_query(self, query: dict) -> list[str]:
        """Set controls from URL query strings; return one message per refused value.

        Values may be parsed already (panel's ``Location.query_params``) or strings in JSON,
        Python literal (what ``Location`` writes) or plain form; each is validated on its
        own and a refused one leaves its default.
        """
        errors = []
        for pname, qname in QUERY.items():
            if qname not in query:
                continue
            raw = query[qname]
            p = self.param[pname]
            value = _parse(raw)
            if isinstance(p, param.ListSelector) and isinstance(value, str):
                value = [v for v in value.split(",") if v]  # hand-written "note,tidal"
            try:
                setattr(self, pname, value)
            except Exception:
                errors.append(f"{qname} must be {_valid(p)}, got {raw!r}; using the default "
                              f"{getattr(self, pname)!r}")
        return errors


def _parse(raw):
    if not isinstance(raw, str):
        return raw
    for parse in (json.loads, ast.literal_eval):
        try:
            return parse(raw)
        except (ValueError, SyntaxError):
            pass
    return raw


def _valid(p: param.Parameter) -> str:
    if isinstance(p, param.ListSelector):
        return f"a list from {p.objects}"
    if isinstance(p, param.Selector):
        return f"one of {p.objects}"
    if isinstance(p, param.Boolean):
        return "true or false"
    if isinstance(p, param.Number):
        kind = "an integer" if isinstance(p, param.Integer) else "a number"
        return f"{kind} in [{p.bounds[0]}, {p.bounds[1]}]"
    return "valid"
