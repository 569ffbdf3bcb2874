"""The review inputs: one frozen value for what a reviewer chooses (no Panel import here).

:class:`Inputs` holds the dashboard's controls in the units they show (deg, km), with the
defaults of every front end (those the headless commands share are
:data:`tethermodel.review.DEFAULTS`). Each field is declared once (:func:`_control`): its
default, unit, words, sidebar group, label, tooltip, bounds, step and choices. The
dashboard's state (:mod:`app.state`: a parameter per field), its sidebar (:mod:`app.main`),
the URL, the figure and report commands' options and checks (:mod:`app.cli`) and the
report's parameters table are made from these declarations, and every cached computation
of :mod:`app.compute` takes an ``Inputs`` (reduced to the fields it reads,
:meth:`Inputs.only`) as its key. A new control is one field here (and the results that read
it).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass

import tethermodel as tm
from tethermodel import review
from tethermodel.atmosphere import ATMOSPHERES
from tethermodel.review import DEFAULTS as REVIEW

# curves drawn over the time histories: the linear Eq. (5) numerics, then approximations
OVERLAYS = ("eq5", "eq12", "eq13", "eq13-D12", "corrected")
# the Design tab's maps: two of its space's dimensions (the third at the recommended design)
DESIGN_AXES = ("eps_m,eps_L", "eps_m,probe_altitude", "eps_L,probe_altitude")


# the sidebar's groups of controls, in order: group -> the card's title ("" for the
# sliders always shown above the cards)
GROUPS = {"always": "", "more": "More controls",
          "lumped": "Tether material and 3-D (Beyond the Note)",
          "design": "Design requirements (Design tab)"}


def _control(default, unit: str, help_: str, group: str, *, doc: str, label: str | None = None,
             bounds: tuple | None = None, step: float | None = None,
             choices: tuple[str, ...] | None = None):
    """A field of :class:`Inputs` with everything a front end shows of it: its ``unit`` (the
    CLI's help and checks), ``help_`` (the CLI's words), the sidebar ``group``
    (:data:`GROUPS`), the dashboard's ``label`` (param's default from the name if None),
    ``doc`` (the tooltip: symbol, meaning, range), the control's ``bounds`` and ``step``
    (numbers: the slider's range, which the URL and the CLI hold too), and the ``choices``
    of a name or list of names."""
    if group not in GROUPS:
        raise ValueError(f"group must be one of {', '.join(GROUPS)}, got {group!r}")
    return dataclasses.field(default=default, metadata={
        "unit": unit, "help": help_, "group": group, "doc": doc, "label": label,
        "bounds": bounds, "step": step, "choices": choices})


def names(text: str) -> tuple[str, ...]:
    """The items of a list value (the URL's, the CLI's): a JSON list of strings, or names
    separated by commas ('' for none).

    Raises
    ------
    ValueError
        For a JSON list that does not parse or holds anything but strings (an empty
        message: the caller names the expected form).
    """
    if text.startswith("["):
        try:
            items = json.loads(text)
        except (ValueError, RecursionError):
            raise ValueError("") from None
        if not isinstance(items, list) or not all(isinstance(i, str) for i in items):
            raise ValueError("")
        return tuple(items)
    return tuple(v.strip() for v in text.split(",") if v.strip())


@dataclass(frozen=True)
class Inputs:
    """The review inputs (the Note's typical mission, Sec. II, with consistent physics
    first).

    Attributes
    ----------
    eps_m, eps_L : float
        Probe mass ratio m2/m1 and length ratio L2/L1 [-].
    e : float
        Orbiter eccentricity [-].
    H : float
        Scale height of the exponential atmosphere [km].
    atmosphere : str
        One of :data:`tethermodel.atmosphere.ATMOSPHERES`.
    probe_altitude : float
        Perigee altitude of the lower probe [km] (the tether is 100 km long).
    models : tuple of str
        Nonlinear models drawn side by side, the first for the single-model views.
    drag : bool
        Atmospheric drag on tether and probes.
    orbits : int
        Orbits of the time histories [-].
    overlays : tuple of str
        Linear Eq. (5) numerics and analytic approximations drawn over the histories.
    alpha1_0, alpha2_0 : float
        Initial pitch angles [deg].
    strobe_orbits : int
        Perigee passes of the bifurcation diagram (Fig. 1) [-].
    tether_density : float
        Tether material density [kg/m^3] (the lumped-mass tether only).
    youngs_modulus : float
        Tether axial modulus [GPa] (lumped).
    damping_ratio : float
        Tether Kelvin-Voigt damping as the probes' bounce damping ratio [-] (lumped).
    beads : int
        Interior beads per link [-] (lumped).
    inclination : float
        Orbit inclination [deg] (lumped, with rotating_air).
    rotating_air : bool
        The air rotates with the Earth (lumped).
    beta0 : float
        Initial out-of-plane angle (roll) of both links [deg] (lumped).
    target_altitude : float
        Design requirement: the lower probe's steady perigee altitude at or below [km].
    min_separation : float
        Design requirement: the probes' steady vertical separation at or above [km].
    max_pitch : float
        Design requirement: peak |alpha1|, |alpha2| at or below [deg].
    min_tension_fraction : float
        Design requirement: each link's least tension over its steady value at or above [-].
    e_max : float
        Design requirement: the runs' largest eccentricity [-].
    design_axes : str
        The two design-space dimensions the Design tab maps (:data:`DESIGN_AXES`).
    """

    eps_m: float = _control(
        REVIEW["eps_m"], "", "probe mass ratio m2/m1", "always", bounds=(0.05, 2.0),
        step=0.01,
        label="mass ratio εₘ = m₂/m₁",
        doc="eps_m = m2/m1: lower probe mass over upper probe mass [-], 0.05-2 (the Note: "
            "0.2-1)")
    eps_L: float = _control(
        REVIEW["eps_L"], "", "length ratio L2/L1", "always", bounds=(0.005, 0.5),
        step=0.005,
        label="length ratio εₗ = L₂/L₁",
        doc="eps_L = L2/L1: lower tether over upper tether [-], 0.005-0.5 (total 100 km)")
    e: float = _control(
        REVIEW["e"], "", "orbiter eccentricity", "always", bounds=(0.0, 0.1), step=0.001,
        label="eccentricity e",
        doc="e: the orbiter's orbital eccentricity [-], 0-0.1 (the Note: < 0.01)")
    H: float = _control(
        REVIEW["H"], "km", "scale height of the exponential atmosphere", "always",
        bounds=(3.0, 30.0), step=0.5, label="scale height H [km]",
        doc="H: scale height of the exponential atmosphere [km], 3-30 (the density at 130 km "
            "stays USSA 1976's)")
    models: tuple[str, ...] = _control(
        REVIEW["models"], "", "models drawn side by side", "more",
        choices=tm.NONLINEAR_MODELS,
        doc="Nonlinear models drawn side by side (the first for Fig. 1 and Fig. 2): tidal = "
            "consistent gravity gradient, exact = inverse-square gravity, note = the Note's "
            "Eqs. (3)-(4)")
    drag: bool = _control(REVIEW["drag"], "", "atmospheric drag", "more",
                          doc="Atmospheric drag on the tether and both probes")
    atmosphere: str = _control(
        REVIEW["atmosphere"], "", "atmosphere model", "more", choices=tuple(ATMOSPHERES),
        doc="Density model: exponential (H above), USSA 1976, or NRLMSIS 2.1 (moderate space "
            "weather)")
    probe_altitude: float = _control(
        REVIEW["probe_altitude"], "km", "lower probe perigee altitude", "more",
        bounds=(90.0, 200.0), step=1.0,
        label="lower probe perigee altitude h₂ [km]",
        doc="h2: the lower probe's altitude at perigee [km], 90-200 (the orbiter 100 km above "
            "it)")
    orbits: int = _control(10, "", "orbits of the time histories", "more", bounds=(1, 50),
                           label="orbits shown", doc="Orbits of the time histories [-], 1-50")
    overlays: tuple[str, ...] = _control(
        ("corrected",), "", "curves over the histories, comma-separated: " + ", ".join(OVERLAYS),
        "more", choices=OVERLAYS,
        doc="Linear Eq. (5) and analytic approximations drawn over the time histories "
            "(without drag)")
    alpha1_0: float = _control(
        0.0, "deg", "initial pitch of link 1", "more", bounds=(-30.0, 30.0), step=0.5,
        label="α₁(0) [deg]",
        doc="alpha1(0): the upper link's pitch at release [deg], -30 to 30")
    alpha2_0: float = _control(
        0.0, "deg", "initial pitch of link 2", "more", bounds=(-30.0, 30.0), step=0.5,
        label="α₂(0) [deg]",
        doc="alpha2(0): the lower link's pitch at release [deg], -30 to 30")
    # (Fig. 1 refines to 200 e x 200 perigees, issue 19)
    strobe_orbits: int = _control(
        200, "", "perigee passes of Fig. 1", "more", bounds=(10, 300),
        label="perigee passes (Fig. 1)",
        doc="Perigee passages sampled per eccentricity in Fig. 1 [-], 10-300")
    tether_density: float = _control(
        970.0, "kg/m^3", "tether material density (lumped)", "lumped", bounds=(500.0, 2000.0),
        step=10.0, label="tether density ρₜ [kg/m³]",
        doc="rho_t: tether material density [kg/m^3], 500-2000 (970 polyethylene fibre, 1440 "
            "aramid); the lumped tether only")
    youngs_modulus: float = _control(
        110.0, "GPa", "tether axial modulus (lumped)", "lumped", bounds=(1.0, 300.0), step=1.0,
        label="tether modulus E [GPa]",
        doc="E: tether axial modulus [GPa], 1-300 (fibres 100-120, a braid lower); the lumped "
            "tether only")
    damping_ratio: float = _control(
        0.05, "", "tether damping as the probes' bounce damping ratio (lumped)", "lumped",
        bounds=(0.0, 0.5), step=0.01, label="tether damping ratio ζ",
        doc="zeta: Kelvin-Voigt damping as the probes' bounce damping ratio [-], 0-0.5; the "
            "lumped tether only")
    beads: int = _control(
        10, "", "interior beads per link (lumped)", "lumped", bounds=(2, 30),
        label="beads per link",
        doc="N: interior beads per link of the lumped tether [-], 2-30")
    inclination: float = _control(
        0.0, "deg", "orbit inclination (lumped, rotating air)", "lumped", bounds=(0.0, 180.0),
        step=0.5, label="inclination i [deg]",
        doc="i: orbit inclination [deg], 0-180; sets the cross-track wind of rotating air "
            "(lumped tether)")
    rotating_air: bool = _control(
        False, "", "the air rotates with the Earth (lumped)", "lumped",
        doc="The air rotates with the Earth (lumped tether): a cross-track wind "
            "omega_E r sin(i) cos(u)")
    beta0: float = _control(
        0.0, "deg", "initial roll of both links (lumped)", "lumped", bounds=(-10.0, 10.0),
        step=0.1, label="initial roll β(0) [deg]",
        doc="beta(0): both links' out-of-plane angle at release [deg], -10 to 10 (lumped "
            "tether)")
    target_altitude: float = _control(
        125.0, "km", "design: the lower probe's steady perigee altitude at or below", "design",
        bounds=(90.0, 200.0), step=1.0, label="target altitude [km]",
        doc="Requirement: the lower probe's perigee altitude in the drag equilibrium at or "
            "below this [km], 90-200 (the Design tab)")
    min_separation: float = _control(
        1.0, "km", "design: the probes' steady vertical separation at or above", "design",
        bounds=(0.0, 20.0), step=0.1, label="min probe separation [km]",
        doc="Requirement: the probes' vertical separation in the drag equilibrium at or above "
            "this [km], 0-20")
    max_pitch: float = _control(
        20.0, "deg", "design: peak |alpha1|, |alpha2| at or below", "design",
        bounds=(1.0, 60.0), step=0.5, label="max pitch [deg]",
        doc="Requirement: peak |alpha1|, |alpha2| over 60 orbits from the drag equilibrium at "
            "every e up to e_max at or below this [deg], 1-60")
    min_tension_fraction: float = _control(
        0.2, "", "design: each link's least tension over its steady value at or above",
        "design", bounds=(0.0, 0.9), step=0.05, label="min tension / steady",
        doc="Requirement: each link's least tension over the runs at or above this fraction "
            "of its steady value [-], 0-0.9")
    e_max: float = _control(
        0.01, "", "design: the runs' largest eccentricity", "design", bounds=(0.0, 0.05),
        step=0.001, label="design e_max",
        doc="Requirement: the runs' largest eccentricity [-], 0-0.05 (every e in [0, e_max]: "
            "3 runs per design)")
    design_axes: str = _control(
        "eps_m,eps_L", "", "the Design tab's map: " + " | ".join(DESIGN_AXES), "design",
        choices=DESIGN_AXES, label="design map axes",
        doc="The two design dimensions the Design tab maps; the third is held at the "
            "recommended design's value")

    def __post_init__(self):
        for f in dataclasses.fields(self):
            allowed, value = f.metadata["choices"], getattr(self, f.name)
            if allowed is None:
                continue
            if isinstance(f.default, tuple):  # a list of names
                value = tuple(value)
                object.__setattr__(self, f.name, value)
                if any(v not in allowed for v in value) or len(set(value)) != len(value):
                    raise ValueError(f"{f.name} must be distinct names from "
                                     f"{', '.join(allowed)}, got {value!r}")
            elif value not in allowed:
                raise ValueError(f"{f.name} must be one of {', '.join(allowed)}, got {value!r}")
        if not self.models:
            raise ValueError("models must name at least one model")

    @property
    def model(self) -> str:
        """The model of the single-model views (Fig. 1, Fig. 2): the first one chosen."""
        return self.models[0]

    def mission(self) -> tm.Mission:
        """The Mission of these inputs (total tether 100 km, Note Sec. II) [SI]."""
        return review.mission(self.eps_m, self.eps_L, self.e, self.H, self.atmosphere,
                              self.probe_altitude, tether_density=self.tether_density,
                              youngs_modulus=self.youngs_modulus * 1e9,
                              damping_ratio=self.damping_ratio,
                              inclination=math.radians(self.inclination))

    def requirements(self):
        """The Design tab's requirements (:class:`tethermodel.selection.Requirements`, SI)."""
        from tethermodel.selection import Requirements

        return Requirements(target_altitude=self.target_altitude * 1e3,
                            min_separation=self.min_separation * 1e3,
                            max_pitch_deg=self.max_pitch,
                            min_tension_fraction=self.min_tension_fraction, e_max=self.e_max)

    def params(self) -> tm.Params:
        """Dimensionless parameters (with lam) of these inputs."""
        return self.mission().params()

    def only(self, *names: str) -> Inputs:
        """These inputs with every field but ``names`` at its default: the key of a
        computation that reads only ``names`` (so that another control's change keeps
        its cached result). H is at its default too where the atmosphere does not read
        it (:func:`tethermodel.review.reads_H`: an H release with the standard
        atmosphere keeps every result)."""
        values = {n: getattr(self, n) for n in names}
        if not review.reads_H(values.get("atmosphere", REVIEW["atmosphere"])):
            values.pop("H", None)
        return dataclasses.replace(Inputs(), **values)

    def replace(self, **changes) -> Inputs:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)


DEFAULT = Inputs()  # every front end's defaults
FIELDS = tuple(f.name for f in dataclasses.fields(Inputs))
# field -> its declaration (unit, help, group, doc, label, bounds, step, choices: _control)
CONTROLS = {f.name: dict(f.metadata) for f in dataclasses.fields(Inputs)}
# sidebar group -> its fields, in declaration order
GROUPED = {g: tuple(n for n in FIELDS if CONTROLS[n]["group"] == g) for g in GROUPS}
PHYSICS = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude")  # the Mission's fields
# the tether material and the lumped model's own controls (the rigid models ignore them)
TETHER = GROUPED["lumped"]
# the Design tab's requirements (the search's limits and its runs' span)
REQUIREMENTS = ("target_altitude", "min_separation", "max_pitch", "min_tension_fraction",
                "e_max")
