"""The Note's claims, each with the number that decides it (docs/reproducing-the-note.md).

Model logic, headless: the CLI's ``claims`` command and the review report read the same rows.
"""

from __future__ import annotations

import math

import numpy as np

from .feasibility import feasibility
from .linear import modes, resonance_eps_L
from .maps import bifurcation
from .mission import Mission
from .params import check_type
from .steady import steady_pitch

DEG = 180 / math.pi


def claims(mission: Mission, *, feasibility_orbits: int = 20) -> list[dict]:
    """The Note's claims, each with the Note's-model and consistent (tidal) numbers and a
    verdict.

    Parameters
    ----------
    mission : Mission
        The mission whose ratios, orbit and atmosphere the claims are checked at.
    feasibility_orbits : int
        Orbits from rest of the feasibility claim's runs (:func:`tethermodel.feasibility`,
        its default limits) [-].

    Returns
    -------
    list of dict
        ``claim``, ``note_model``, ``consistent`` (and some ``exact_gravity``,
        ``first_order``), ``verdict`` and ``unit`` (the unit of the numbers; ``-`` for a
        ratio).
    """
    check_type("mission", mission, Mission)
    m = mission
    p = m.params()
    note, tidal, exact = (modes(p, k) for k in ("note", "tidal", "exact"))
    out = [
        {"claim": "slow-mode amplitude ratio alpha2/alpha1 about 4 (Eq. (9), Sec. IV)",
         "note_model": note.ratio[0], "consistent": tidal.ratio[0],
         "exact_gravity": exact.ratio[0], "unit": "alpha2/alpha1 [-]",
         "verdict": "holds for the Note's model only; consistent gravity gives a rigid (1, 1) "
                    "swing"},
        {"claim": "omega1 slightly below sqrt(3) (Eq. (8))", "note_model": note.omega[0],
         "consistent": tidal.omega[0], "exact_gravity": exact.omega[0],
         "unit": "omega1 [orbital rate]",
         "verdict": "artefact of the truncated potential (D4, D16): consistent omega1 = sqrt(3)"},
        {"claim": "eccentricity resonance at eps_L = 0.26 for eps_m = 1",
         "note_model": resonance_eps_L(1.0),
         "first_order": resonance_eps_L(1.0, order="first"),
         "consistent": math.nan, "unit": "eps_L [-]",
         "verdict": "first-order artefact (D14): the Note's own model resonates at 0.531; the "
                    "consistent model has no such resonance"},
    ]
    amp = {}
    for model in ("note", "tidal"):
        b = bifurcation(p, [0.001, 0.005, 0.01], 100, model=model)
        amp[model] = (float(np.nanmax(np.abs(b.states[:, :, :2]))) * DEG,
                      bool(b.regular.all()))
    out.append({"claim": "bounded motion for small e (e <= 0.01, from rest, 100 orbits)",
                "note_model": amp["note"][0], "consistent": amp["tidal"][0],
                "verdict": "holds" if amp["note"][1] and amp["tidal"][1] else
                           "does not hold for every model", "unit": "max |alpha| [deg]"})
    feas = {model: feasibility(m, model, start="rest", orbits=feasibility_orbits)
            for model in ("note", "tidal")}
    low = {model: f.lowest for model, f in feas.items()}
    out.append({"claim": "a dual probe reaches about 130 km (lowest feasible perigee of the "
                         "lower probe)",
                "note_model": low["note"], "consistent": low["tidal"], "unit": "km",
                "criterion": feas["tidal"].criterion.replace("tidal model, ", ""),
                "verdict": ("feasible at 130 km for both models" if max(low.values()) <= 130
                            else "feasible at 130 km with consistent physics only"
                            if low["tidal"] <= 130 else "not feasible at 130 km")
                           + " (|alpha| <= 20 deg, tensions >= 20% of steady, from rest)"})
    sn, st = steady_pitch(m, "note"), steady_pitch(m, "tidal")
    out.append({"claim": "drag makes the lower probe pitch more than the upper one",
                "note_model": sn.alpha2 / sn.alpha1, "consistent": st.alpha2 / st.alpha1,
                "unit": "steady alpha2/alpha1 [-]",
                "verdict": "holds for the Note's model; consistent physics: the lower link "
                           "leans less" if st.alpha2 < st.alpha1 else "holds"})
    return out
