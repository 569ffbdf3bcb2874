"""The design review's case: its defaults and its mission, shared by every front end.

A review sets a handful of inputs in the units a person reads (the ratios, e, the scale
height and the lower probe's perigee altitude in km) on the Note's typical mission (Sec. II:
a 100 km tether below the orbiter). :data:`DEFAULTS` are the dashboard's (``app.inputs``)
and the ``tethermodel`` command's, and :func:`mission` makes the :class:`Mission` of such
inputs for both.
"""

from __future__ import annotations

from .atmosphere import ATMOSPHERES, Exponential
from .mission import Mission

_NOTE = Mission()  # the Note's typical mission (Sec. II), on a circular orbit
TETHER_LENGTH = _NOTE.length  # [m], total

# the review's defaults, in the units a front end shows: Mission's own where it has them
# (the probes, the tether, the exponential air), on an orbit of e = 0.005 (the Note's
# eccentricities are below 0.01), with drag, the consistent tidal model first and the
# Note's beside it
DEFAULTS = {
    "eps_m": _NOTE.eps_m,
    "eps_L": _NOTE.eps_L,
    "e": 0.005,
    "H": _NOTE.atmosphere.H / 1e3,  # [km]
    "atmosphere": "exponential",
    "probe_altitude": _NOTE.probe_perigee_altitude / 1e3,  # [km]
    "models": ("tidal", "note"),
    "drag": True,
}


def mission(eps_m: float, eps_L: float, e: float, H: float, atmosphere: str,
            probe_altitude: float, **fields) -> Mission:
    """The Mission of a review's inputs (validated: a bad value raises ValueError).

    Parameters
    ----------
    eps_m, eps_L : float
        Probe mass ratio m2/m1 and length ratio L2/L1 [-].
    e : float
        Eccentricity [-].
    H : float
        Scale height of the exponential air [km] (the other atmospheres have their own).
    atmosphere : str
        A name of :data:`tethermodel.atmosphere.ATMOSPHERES`, with its defaults.
    probe_altitude : float
        The lower probe's perigee altitude [km]; the orbiter's is 100 km above it.
    **fields
        Other :class:`Mission` fields, in SI.
    """
    if atmosphere not in ATMOSPHERES:
        raise ValueError(f"atmosphere must be one of {', '.join(ATMOSPHERES)}, "
                         f"got {atmosphere!r}")
    kind = ATMOSPHERES[atmosphere]
    air = kind(H=H * 1e3) if reads_H(atmosphere) else kind()
    return Mission(eps_m=eps_m, eps_L=eps_L, e=e, atmosphere=air,
                   perigee_altitude=probe_altitude * 1e3 + TETHER_LENGTH, **fields)


def reads_H(atmosphere: str) -> bool:
    """Whether :func:`mission` reads the scale height H with ``atmosphere`` (a name of
    :data:`tethermodel.atmosphere.ATMOSPHERES`): the exponential air's alone, the others
    have their own."""
    return atmosphere == Exponential.name
