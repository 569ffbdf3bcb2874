"""Dashboard state: every control as a param Parameter (no Panel import here)."""

from __future__ import annotations

import json
import re
import urllib.parse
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

    def apply_query(self, query) -> list[str]:
        """Set controls from a URL query; return one plain-text message per refused value.

        Parameters
        ----------
        query : mapping
            Query name -> raw value: a string, or the list of every value the URL gave that
            name (as Tornado's ``request.arguments``, bytes or str). Each value is parsed
            strictly by the control's type (:func:`parse_value`): a number in ASCII decimal
            form, ``true``/``false``, a name from the control's list, a comma-separated or
            JSON list without repeats. A refused value (or a name given more than once)
            leaves the default; unknown names are listed once.

        Returns
        -------
        list of str
            Messages meant to be shown as text (never as HTML or Markdown).
        """
        errors, unknown = [], []
        names = {q: p for p, q in QUERY.items()}
        for qname, raw in query.items():
            qname = _text(qname)
            if qname.startswith("bokeh-"):
                continue  # the server's own arguments (session id, absolute URL)
            if qname not in names:
                unknown.append(qname)
                continue
            values = list(raw) if isinstance(raw, list | tuple) else [raw]
            pname = names[qname]
            p = self.param[pname]
            if len(values) != 1:
                errors.append(f"{qname} was given {len(values)} times; using the default "
                              f"{_show(getattr(self, pname))}")
                continue
            text = _text(values[0])
            try:
                value = parse_value(p, text)
                setattr(self, pname, value)  # param checks the bounds
            except ValueError as exc:  # a reason of parse_value's, or param's bounds check
                reason = str(exc) if str(exc).startswith(" (") else ""
                errors.append(f"{qname} must be {_valid(p)}{reason}, got {_show(text)}; "
                              f"using the default {_show(getattr(self, pname))}")
        if unknown:
            shown = ", ".join(_show(n) for n in unknown[:MAX_LISTED])
            more = f" and {len(unknown) - MAX_LISTED} more" if len(unknown) > MAX_LISTED else ""
            errors.append(f"unknown URL parameters ignored: {shown}{more}")
        return errors

    def query(self) -> str:
        """The URL query of the current controls (``?eps_m=0.5&...``), which
        :meth:`apply_query` reads back to the same state."""
        return "?" + urllib.parse.urlencode(
            {q: format_value(self.param[p], getattr(self, p)) for p, q in QUERY.items()},
            safe=",")


# a value longer than this is refused unread; messages show at most SHOWN characters of it
MAX_VALUE_CHARS = 200
SHOWN = 40
MAX_LISTED = 10  # unknown names listed by name
NON_EMPTY = ("models",)  # list controls that need at least one entry
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]{1,3})?")
_INTEGER = re.compile(r"[+-]?[0-9]{1,9}")


def _text(raw) -> str:
    """A query name or value as text (bytes decoded as UTF-8, undecodable bytes replaced)."""
    if isinstance(raw, bytes):
        return raw.decode("utf-8", errors="replace")
    return raw if isinstance(raw, str) else repr(raw)


def _show(value) -> str:
    """A value for a message: its repr, cut to SHOWN characters (with the full length)."""
    text = value if isinstance(value, str) else str(value)
    if len(text) > SHOWN:
        return f"{text[:SHOWN]!r}... ({len(text)} characters)"
    return repr(text) if isinstance(value, str) else text


def parse_value(p: param.Parameter, text: str):
    """The value of control ``p`` that the URL text ``text`` stands for.

    Raises
    ------
    ValueError
        With a reason (or an empty message when the expected form says it all).
    """
    if len(text) > MAX_VALUE_CHARS:
        raise ValueError(f" (at most {MAX_VALUE_CHARS} characters)")
    text = text.strip()
    if isinstance(p, param.Boolean):
        if text.lower() not in ("true", "false", "1", "0"):
            raise ValueError("")
        return text.lower() in ("true", "1")
    if isinstance(p, param.Integer):
        if not _INTEGER.fullmatch(text):
            raise ValueError("")
        return int(text)
    if isinstance(p, param.Number):
        if not _NUMBER.fullmatch(text):
            raise ValueError("")
        return float(text)
    if isinstance(p, param.ListSelector):
        items = _list(text)
        if len(set(items)) != len(items):
            raise ValueError(" (each at most once)")
        if not items and p.name in NON_EMPTY:
            raise ValueError(" (at least one)")
        if any(i not in p.objects for i in items):
            raise ValueError("")
        return items
    if isinstance(p, param.Selector):
        if text not in p.objects:
            raise ValueError("")
        return text
    raise ValueError("")  # pragma: no cover - every control has one of the types above


def _list(text: str) -> list[str]:
    """Items of a list value: a JSON list of strings or comma-separated names."""
    if text.startswith("["):
        try:
            items = json.loads(text)
        except (ValueError, RecursionError):
            raise ValueError("") from None
        if not isinstance(items, list) or not all(isinstance(i, str) for i in items):
            raise ValueError("")
        return items
    return [v.strip() for v in text.split(",") if v.strip()]


def format_value(p: param.Parameter, value) -> str:
    """``value`` of control ``p`` as URL text (what :func:`parse_value` reads)."""
    if isinstance(p, param.Boolean):
        return "true" if value else "false"
    if isinstance(p, param.ListSelector):
        return ",".join(value)
    if isinstance(p, param.Integer):
        return str(int(value))
    if isinstance(p, param.Number):
        return repr(float(value))
    return str(value)


def _valid(p: param.Parameter) -> str:
    if isinstance(p, param.ListSelector):
        return f"a comma-separated list from {', '.join(p.objects)}"
    if isinstance(p, param.Selector):
        return f"one of {', '.join(p.objects)}"
    if isinstance(p, param.Boolean):
        return "true or false"
    if isinstance(p, param.Number):
        kind = "an integer" if isinstance(p, param.Integer) else "a number"
        return f"{kind} in [{p.bounds[0]}, {p.bounds[1]}]"
    return "valid"  # pragma: no cover
