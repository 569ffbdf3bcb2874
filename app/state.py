"""Dashboard state: every control as a param Parameter (no Panel import here)."""

from __future__ import annotations

import json
import re
import urllib.parse
import weakref

import param

import tethermodel as tm
from tethermodel.atmosphere import ATMOSPHERES

from .inputs import DEFAULT as D
from .inputs import DESIGN_AXES, FIELDS, OVERLAYS, Inputs

# control -> URL query name (the contract of design-review links): the controls' own names
QUERY = {name: name for name in FIELDS}

# every DashboardState not yet garbage-collected: one per open session (the server's
# /sessions endpoint reports it, and tests check that closed sessions free theirs)
LIVE_STATES: weakref.WeakSet = weakref.WeakSet()


class DashboardState(param.Parameterized):
    """What the user has chosen: a parameter per field of :class:`app.inputs.Inputs`, of the
    same name and default, with the control's bounds and label."""

    eps_m = param.Number(D.eps_m, bounds=(0.05, 2.0), step=0.01, label="mass ratio εₘ = m₂/m₁",
                         doc="eps_m = m2/m1: lower probe mass over upper probe mass [-], "
                             "0.05-2 (the Note: 0.2-1)")
    eps_L = param.Number(D.eps_L, bounds=(0.005, 0.5), step=0.005, label="length ratio εₗ = L₂/L₁",
                         doc="eps_L = L2/L1: lower tether over upper tether [-], 0.005-0.5 "
                             "(total 100 km)")
    e = param.Number(D.e, bounds=(0.0, 0.1), step=0.001, label="eccentricity e",
                     doc="e: the orbiter's orbital eccentricity [-], 0-0.1 (the Note: < 0.01)")
    H = param.Number(D.H, bounds=(3.0, 30.0), step=0.5, label="scale height H [km]",
                     doc="H: scale height of the exponential atmosphere [km], 3-30 (the "
                         "density at 130 km stays USSA 1976's)")
    models = param.ListSelector(default=list(D.models), objects=list(tm.NONLINEAR_MODELS),
                                doc="Nonlinear models drawn side by side (the first for Fig. 1 "
                                    "and Fig. 2): tidal = consistent gravity gradient, exact = "
                                    "inverse-square gravity, note = the Note's Eqs. (3)-(4)")
    drag = param.Boolean(D.drag, doc="Atmospheric drag on the tether and both probes")
    atmosphere = param.Selector(default=D.atmosphere, objects=list(ATMOSPHERES),
                                doc="Density model: exponential (H above), USSA 1976, or "
                                    "NRLMSIS 2.1 (moderate space weather)")
    probe_altitude = param.Number(D.probe_altitude, bounds=(90.0, 200.0), step=1.0,
                                  label="lower probe perigee altitude h₂ [km]",
                                  doc="h2: the lower probe's altitude at perigee [km], 90-200 "
                                      "(the orbiter 100 km above it)")
    orbits = param.Integer(D.orbits, bounds=(1, 50), label="orbits shown",
                           doc="Orbits of the time histories [-], 1-50")
    overlays = param.ListSelector(default=list(D.overlays), objects=list(OVERLAYS),
                                  doc="Linear Eq. (5) and analytic approximations drawn over "
                                      "the time histories (without drag)")
    alpha1_0 = param.Number(D.alpha1_0, bounds=(-30.0, 30.0), step=0.5, label="α₁(0) [deg]",
                            doc="alpha1(0): the upper link's pitch at release [deg], -30 to 30")
    alpha2_0 = param.Number(D.alpha2_0, bounds=(-30.0, 30.0), step=0.5, label="α₂(0) [deg]",
                            doc="alpha2(0): the lower link's pitch at release [deg], -30 to 30")
    strobe_orbits = param.Integer(D.strobe_orbits, bounds=(10, 300),
                                  label="perigee passes (Fig. 1)",
                                  doc="Perigee passages sampled per eccentricity in Fig. 1 "
                                      "[-], 10-300")

    tether_density = param.Number(D.tether_density, bounds=(500.0, 2000.0), step=10.0,
                                  label="tether density ρₜ [kg/m³]",
                                  doc="rho_t: tether material density [kg/m^3], 500-2000 "
                                      "(970 polyethylene fibre, 1440 aramid); the lumped "
                                      "tether only")
    youngs_modulus = param.Number(D.youngs_modulus, bounds=(1.0, 300.0), step=1.0,
                                  label="tether modulus E [GPa]",
                                  doc="E: tether axial modulus [GPa], 1-300 (fibres 100-120, "
                                      "a braid lower); the lumped tether only")
    damping_ratio = param.Number(D.damping_ratio, bounds=(0.0, 0.5), step=0.01,
                                 label="tether damping ratio ζ",
                                 doc="zeta: Kelvin-Voigt damping as the probes' bounce "
                                     "damping ratio [-], 0-0.5; the lumped tether only")
    beads = param.Integer(D.beads, bounds=(2, 30), label="beads per link",
                          doc="N: interior beads per link of the lumped tether [-], 2-30")
    inclination = param.Number(D.inclination, bounds=(0.0, 180.0), step=0.5,
                               label="inclination i [deg]",
                               doc="i: orbit inclination [deg], 0-180; sets the cross-track "
                                   "wind of rotating air (lumped tether)")
    rotating_air = param.Boolean(D.rotating_air,
                                 doc="The air rotates with the Earth (lumped tether): a "
                                     "cross-track wind omega_E r sin(i) cos(u)")
    beta0 = param.Number(D.beta0, bounds=(-10.0, 10.0), step=0.1, label="initial roll β(0) [deg]",
                         doc="beta(0): both links' out-of-plane angle at release [deg], -10 "
                             "to 10 (lumped tether)")

    target_altitude = param.Number(D.target_altitude, bounds=(90.0, 200.0), step=1.0,
                                   label="target altitude [km]",
                                   doc="Requirement: the lower probe's perigee altitude in the "
                                       "drag equilibrium at or below this [km], 90-200 (the "
                                       "Design tab)")
    min_separation = param.Number(D.min_separation, bounds=(0.0, 20.0), step=0.1,
                                  label="min probe separation [km]",
                                  doc="Requirement: the probes' vertical separation in the "
                                      "drag equilibrium at or above this [km], 0-20")
    max_pitch = param.Number(D.max_pitch, bounds=(1.0, 60.0), step=0.5,
                             label="max pitch [deg]",
                             doc="Requirement: peak |alpha1|, |alpha2| over 60 orbits from the "
                                 "drag equilibrium at every e up to e_max at or below this "
                                 "[deg], 1-60")
    min_tension_fraction = param.Number(D.min_tension_fraction, bounds=(0.0, 0.9), step=0.05,
                                        label="min tension / steady",
                                        doc="Requirement: each link's least tension over the "
                                            "runs at or above this fraction of its steady "
                                            "value [-], 0-0.9")
    e_max = param.Number(D.e_max, bounds=(0.0, 0.05), step=0.001, label="design e_max",
                         doc="Requirement: the runs' largest eccentricity [-], 0-0.05 (every "
                             "e in [0, e_max]: 3 runs per design)")
    design_axes = param.Selector(default=D.design_axes, objects=list(DESIGN_AXES),
                                 label="design map axes",
                                 doc="The two design dimensions the Design tab maps; the "
                                     "third is held at the recommended design's value")

    def __init__(self, **params):
        super().__init__(**params)
        LIVE_STATES.add(self)

    def inputs(self) -> Inputs:
        """The current controls as one frozen value (the argument of every figure)."""
        return Inputs(**{name: getattr(self, name) for name in FIELDS})

    def mission(self) -> tm.Mission:
        """The Mission of the current controls (total tether 100 km, Note Sec. II)."""
        return self.inputs().mission()

    def params(self) -> tm.Params:
        """Dimensionless parameters (with lam) of the current controls."""
        return self.mission().params()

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
