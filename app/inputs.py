"""The review inputs: one frozen value for what a reviewer chooses (no Panel import here).

:class:`Inputs` holds the dashboard's controls in the units they show (deg, km), with the
defaults of every front end: the dashboard's state has a parameter of the same name for
each field (:mod:`app.state`), the CLI's options and the report take their defaults from
here, and every cached computation of :mod:`app.compute` takes an ``Inputs`` (reduced to
the fields it reads, :meth:`Inputs.only`) as its key. A new control is one field here and
the state's parameter of the same name.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import tethermodel as tm
from tethermodel.atmosphere import ATMOSPHERES

# curves drawn over the time histories: the linear Eq. (5) numerics, then approximations
OVERLAYS = ("eq5", "eq12", "eq13", "eq13-D12", "corrected")
TETHER_LENGTH = 100e3  # [m], total, the Note's Sec. II
# the Design tab's maps: two of its space's dimensions (the third at the recommended design)
DESIGN_AXES = ("eps_m,eps_L", "eps_m,probe_altitude", "eps_L,probe_altitude")


def _control(default, unit: str, help_: str):
    """A field of :class:`Inputs` with its unit and its words (the CLI's help reads them)."""
    return dataclasses.field(default=default, metadata={"unit": unit, "help": help_})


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

    eps_m: float = _control(0.5, "", "probe mass ratio m2/m1")
    eps_L: float = _control(0.02, "", "length ratio L2/L1")
    e: float = _control(0.005, "", "orbiter eccentricity")
    H: float = _control(10.0, "km", "scale height of the exponential atmosphere")
    atmosphere: str = _control("exponential", "", "atmosphere model")
    probe_altitude: float = _control(130.0, "km", "lower probe perigee altitude")
    models: tuple[str, ...] = _control(("tidal", "note"), "", "models drawn side by side")
    drag: bool = _control(True, "", "atmospheric drag")
    orbits: int = _control(10, "", "orbits of the time histories")
    overlays: tuple[str, ...] = _control(("corrected",), "",
                                         "curves over the histories, comma-separated: "
                                         + ", ".join(OVERLAYS))
    alpha1_0: float = _control(0.0, "deg", "initial pitch of link 1")
    alpha2_0: float = _control(0.0, "deg", "initial pitch of link 2")
    # (Fig. 1 refines to 200 e x 200 perigees, issue 19)
    strobe_orbits: int = _control(200, "", "perigee passes of Fig. 1")
    tether_density: float = _control(970.0, "kg/m^3", "tether material density (lumped)")
    youngs_modulus: float = _control(110.0, "GPa", "tether axial modulus (lumped)")
    damping_ratio: float = _control(0.05, "", "tether damping as the probes' bounce damping "
                                    "ratio (lumped)")
    beads: int = _control(10, "", "interior beads per link (lumped)")
    inclination: float = _control(0.0, "deg", "orbit inclination (lumped, rotating air)")
    rotating_air: bool = _control(False, "", "the air rotates with the Earth (lumped)")
    beta0: float = _control(0.0, "deg", "initial roll of both links (lumped)")
    target_altitude: float = _control(125.0, "km", "design: the lower probe's steady perigee "
                                      "altitude at or below")
    min_separation: float = _control(1.0, "km", "design: the probes' steady vertical "
                                     "separation at or above")
    max_pitch: float = _control(20.0, "deg", "design: peak |alpha1|, |alpha2| at or below")
    min_tension_fraction: float = _control(0.2, "", "design: each link's least tension over "
                                           "its steady value at or above")
    e_max: float = _control(0.01, "", "design: the runs' largest eccentricity")
    design_axes: str = _control("eps_m,eps_L", "", "the Design tab's map: "
                                + " | ".join(DESIGN_AXES))

    def __post_init__(self):
        if self.design_axes not in DESIGN_AXES:
            raise ValueError(f"design_axes must be one of {', '.join(DESIGN_AXES)}, got "
                             f"{self.design_axes!r}")
        if self.atmosphere not in ATMOSPHERES:
            raise ValueError(f"atmosphere must be one of {', '.join(ATMOSPHERES)}, got "
                             f"{self.atmosphere!r}")
        for name, allowed in (("models", tm.NONLINEAR_MODELS), ("overlays", OVERLAYS)):
            value = tuple(getattr(self, name))
            object.__setattr__(self, name, value)
            if any(v not in allowed for v in value) or len(set(value)) != len(value):
                raise ValueError(f"{name} must be distinct names from {', '.join(allowed)}, "
                                 f"got {value!r}")
        if not self.models:
            raise ValueError("models must name at least one model")

    @property
    def model(self) -> str:
        """The model of the single-model views (Fig. 1, Fig. 2): the first one chosen."""
        return self.models[0]

    def mission(self) -> tm.Mission:
        """The Mission of these inputs (total tether 100 km, Note Sec. II) [SI]."""
        kind = ATMOSPHERES[self.atmosphere]
        atm = kind(H=self.H * 1e3) if self.atmosphere == "exponential" else kind()
        return tm.Mission(eps_m=self.eps_m, eps_L=self.eps_L, e=self.e,
                          perigee_altitude=self.probe_altitude * 1e3 + TETHER_LENGTH,
                          atmosphere=atm, tether_density=self.tether_density,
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
        its cached result)."""
        return dataclasses.replace(Inputs(), **{n: getattr(self, n) for n in names})

    def replace(self, **changes) -> Inputs:
        """A copy with ``changes``."""
        return dataclasses.replace(self, **changes)


DEFAULT = Inputs()  # every front end's defaults
FIELDS = tuple(f.name for f in dataclasses.fields(Inputs))
PHYSICS = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude")  # the Mission's fields
# the tether material and the lumped model's own controls (the rigid models ignore them)
TETHER = ("tether_density", "youngs_modulus", "damping_ratio", "beads", "inclination",
          "rotating_air", "beta0")
# the Design tab's requirements (the search's limits and its runs' span)
REQUIREMENTS = ("target_altitude", "min_separation", "max_pitch", "min_tension_fraction",
                "e_max")
