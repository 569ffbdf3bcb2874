"""The Note's claims, each with the Note's stated value and the numbers that decide it
(docs/reproducing-the-note.md).

Model logic, headless: the CLI's ``claims`` command and the review report read the same rows.
Every row has the columns of :data:`COLUMNS`; a number that does not apply is NaN.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .feasibility import Feasibility, feasibility
from .linear import modes, resonance_eps_L
from .maps import FIG2_EPS_M, bifurcation, bifurcation_drag_pair, parameter_map
from .mission import Mission
from .models import NONLINEAR_MODELS, REGISTRY
from .params import check_type
from .release import RELEASE_E, RIGID_ERROR, release
from .steady import steady_pitch

DEG = 180 / math.pi
MODELS = NONLINEAR_MODELS  # the models of the number columns, then the lumped tether's
COLUMNS = ("claim", "stated", *(REGISTRY[k].column for k in MODELS), "lumped", "unit",
           "verdict")
# the runs behind the amplitude claims: from rest, over this many orbits
TREND_ORBITS = 40
SMALL_E = (0.001, 0.005, 0.01)  # "small eccentricities" (the Note: e < 0.01)
# the lower link shrunk to 0.5 km (a twentieth of a scale height): the two probes as one on
# the same tether (0.001 gave the same lowest altitudes at five times the cost)
SINGLE_PROBE_EPS_L = 0.005
TREND_BAND = 0.05  # a Fig. 2 trend: an amplitude change of more than 5% either way


def _row(claim: str, stated: str, values: dict, unit: str, verdict: str, **extra) -> dict:
    """A claims row: ``values`` {model: number} in the columns of MODELS and "lumped"
    (the lumped-mass tether, :mod:`tethermodel.lumped`)."""
    cols = {**{k: REGISTRY[k].column for k in MODELS}, "lumped": "lumped"}
    row = {"claim": claim, "stated": stated, "unit": unit, "verdict": verdict, **extra}
    row.update({cols[k]: float(values.get(k, math.nan)) for k in cols})
    return {k: row[k] for k in COLUMNS} | extra


def _holds(flags: dict) -> str:
    """'holds for every model', 'holds for the Note's model only', ... from {model: bool}."""
    yes = [k for k in MODELS if flags[k]]
    if len(yes) == len(MODELS):
        return "holds for every model"
    if not yes:
        return "does not hold for any model"
    return "holds for " + " and ".join(REGISTRY[k].label for k in yes) + " only"


def _peak_ratio(f: Feasibility, low: bool) -> float:
    """peak |alpha2| / peak |alpha1| at the lowest passing altitude (``low``) or the top
    of the sweep, or NaN."""
    rows = [r for r in f.rows if r.passed] if low else f.rows[:1]
    if not rows:
        return math.nan
    r = min(rows, key=lambda r: r.probe_altitude) if low else rows[0]
    return r.peak2 / r.peak1 if r.peak1 > 0 else math.nan


def claims(mission: Mission, *, feasibility_orbits: int = 20) -> list[dict]:
    """The Note's claims, each with the Note's stated value, the numbers of the Note's
    model, of consistent (tidal) and of exact gravity, and a verdict that follows from them.

    Parameters
    ----------
    mission : Mission
        The mission whose ratios, orbit and atmosphere the claims are checked at.
    feasibility_orbits : int
        Orbits from rest of the feasibility claims' runs (:func:`tethermodel.feasibility`,
        its default limits) [-].

    Returns
    -------
    list of dict
        The keys of :data:`COLUMNS`: ``claim``, ``stated`` (the Note's value or statement,
        text), ``note_model``, ``consistent``, ``exact_gravity`` (numbers in ``unit``, NaN
        where one does not apply), ``unit`` and ``verdict``; some rows add ``first_order``
        or ``criterion``.
    """
    check_type("mission", mission, Mission)
    m = mission
    p = m.params()
    md = {k: modes(p, k) for k in MODELS}
    out = [
        _row("slow-mode amplitude ratio alpha2/alpha1 about 4 (Eq. (9), Sec. IV)", "about 4",
             {k: md[k].ratio[0] for k in MODELS}, "alpha2/alpha1 [-]",
             "holds for the Note's model only; consistent and exact gravity give a rigid "
             "(1, 1) swing" if abs(md["tidal"].ratio[0] - 1) < 0.1 < abs(md["note"].ratio[0] - 1)
             else _holds({k: 3 < md[k].ratio[0] < 5 for k in MODELS})),
        _row("omega1 slightly below sqrt(3) (Eq. (8))", "< 1.732",
             {k: md[k].omega[0] for k in MODELS}, "omega1 [orbital rate]",
             _holds({k: md[k].omega[0] < math.sqrt(3) - 1e-9 for k in MODELS})
             + " (consistent omega1 = sqrt(3): the Note's is an artefact of its truncated "
               "potential, D4, D16)"),
        _row("eccentricity resonance at eps_L = 0.26 for eps_m = 1", "0.26",
             {"note": resonance_eps_L(1.0)}, "eps_L [-]",
             "first-order artefact (D14): the Note's own model resonates at "
             f"{resonance_eps_L(1.0):.3f}; consistent and exact gravity have no such resonance "
             "(omega1 = sqrt(3) > 1)", first_order=resonance_eps_L(1.0, order="first")),
    ]
    bif = {k: bifurcation(p, list(SMALL_E), 100, model=k) for k in MODELS}
    amp = {k: float(np.nanmax(np.abs(b.states[:, :, :2]))) * DEG for k, b in bif.items()}
    out.append(_row("bounded motion for small e (e <= 0.01, from rest, 100 orbits)",
                    "bounded", amp, "max |alpha| at perigee [deg]",
                    _holds({k: bool(b.regular.all()) for k, b in bif.items()})
                    + " (regular: no tumbling, Lyapunov exponent below threshold)"))
    feas = {k: feasibility(m, k, start="rest", orbits=feasibility_orbits) for k in MODELS}
    low = {k: f.lowest for k, f in feas.items()}
    criterion = feas["tidal"].criterion.replace("tidal model, ", "")
    out.append(_row("a dual probe reaches about 130 km (lowest feasible perigee of the "
                    "lower probe)", "130 km", low, "km",
                    _holds({k: low[k] <= 130 for k in MODELS}) + f" ({criterion})",
                    criterion=criterion))
    single_m = dataclasses.replace(m, eps_L=SINGLE_PROBE_EPS_L)
    single = {k: feasibility(single_m, k, start="rest", orbits=feasibility_orbits).lowest
              for k in MODELS}
    out.append(_row("a single-probe tether is preferable for reaching lower altitudes",
                    "lower than the dual probe", single, "km",
                    _holds({k: single[k] < low[k] for k in MODELS})
                    + "; single (both probes merged, lower link "
                      f"{SINGLE_PROBE_EPS_L * m.length / 1e3:g} km) against dual: "
                    + ", ".join(f"{k} {single[k]:.0f} / {low[k]:.0f} km" for k in MODELS)))
    top = {k: _peak_ratio(f, low=False) for k, f in feas.items()}
    bottom = {k: _peak_ratio(f, low=True) for k, f in feas.items()}
    out.append(_row("the ratio alpha2/alpha1 becomes larger at low altitudes",
                    "larger at low altitude", bottom, "peak alpha2/alpha1 [-]",
                    _holds({k: bottom[k] > top[k] for k in MODELS})
                    + "; at the lowest passing altitude against "
                      f"{feas['tidal'].rows[0].probe_altitude:.0f} km: "
                    + ", ".join(f"{k} {bottom[k]:.2f} / {top[k]:.2f}" for k in MODELS)))
    out.extend(_trend_rows(m, p))
    out.append(_drag_at_small_e(m, p))
    st = {k: steady_pitch(m, k) for k in MODELS}
    ratio = {k: s.alpha2 / s.alpha1 for k, s in st.items()}
    out.append(_row("drag makes the lower probe pitch more than the upper one",
                    "alpha2 > alpha1", ratio, "steady alpha2/alpha1 [-]",
                    _holds({k: ratio[k] > 1 for k in MODELS})))
    out.extend(released_rows(m))
    return out


def released_rows(m: Mission) -> list[dict]:
    """The Note's "releasing these assumptions has small effects for small librations and
    tethers of suitable stiffness" (Sec. II) decided by the lumped-mass tether
    (:func:`tethermodel.release.release`): the rigid tidal and exact numbers beside the
    lumped model's, each lumped figure with its resolution estimate, and a verdict row that
    compares like with like (the lumped tether has exact gravity: the rigid exact model)."""
    r = release(m)
    res = r.resolution
    rows = []
    e = f"e = {RELEASE_E:g}, from rest, {r.orbits} orbits"

    def change(x: dict, dx: tuple, j: int) -> str:  # the rigid models' error, relative
        # to the lumped tether's figure (the one that releases the assumptions)
        return (f"the rigid exact model is off by {x['exact'][j] / x['lumped'][j] - 1:+.1%} "
                f"(resolution {dx[j] / abs(x['lumped'][j]):.1%}), the tidal one by "
                f"{x['tidal'][j] / x['lumped'][j] - 1:+.1%}")

    for name, key in ((f"no drag, {e}", "peak_free"),
                      (f"drag, lower probe at {m.probe_perigee_altitude / 1e3:g} km, {e}",
                       "peak_drag")):
        peaks = getattr(r, key)
        for j in range(2):
            rows.append(_row(f"massless inelastic tether: envelope peak |alpha{j + 1}| ({name})",
                             "small effect", {k: v[j] for k, v in peaks.items()}, "deg",
                             change(peaks, res[key], j)))
    for j in range(2):
        rows.append(_row(f"massless inelastic tether: steady drag pitch alpha{j + 1} "
                         "(circular orbit)", "small effect",
                         {k: v[j] for k, v in r.steady.items()}, "deg",
                         change(r.steady, res["steady"], j)))
    rows.append(_row("inelastic tether: static stretch (hanging, no drag)", "inelastic",
                     {"tidal": 0.0, "exact": 0.0, "lumped": r.stretch}, "m",
                     f"{r.stretch:.0f} m of {m.length / 1e3:g} km (resolution "
                     f"{res['stretch']:.1g} m)"))
    rows.append(_row("inelastic tether: bounce period (slowest axial mode)", "none",
                     {"lumped": r.bounce_period}, "s",
                     f"{r.bounce_period:.0f} s, "
                     f"{m.orbital_rate * r.bounce_period / (2 * math.pi):.3f} of an orbit"))
    rows.append(_row("massless straight tether: bow angle at probe 1 (steady drag)",
                     "straight", {"tidal": 0.0, "exact": 0.0, "lumped": r.bow}, "deg",
                     f"{r.bow:.2f} deg (resolution {res['bow']:.2f} deg) between the "
                     f"tether's tangent at the probe and the chord, against a steady pitch "
                     f"of {r.steady['lumped'][0]:.2f} deg"))
    for i, roll in r.roll.items():
        rows.append(_row(f"planar motion: roll forced at the orbital frequency by air "
                         f"rotating with the Earth, inclination {i:g} deg", "in plane",
                         {"tidal": 0.0, "exact": 0.0, "lumped": roll}, "amplitude [deg]",
                         "no roll" if roll == 0 else
                         f"{roll:.3f} deg out of the plane (resolution {res['roll']:.1g} deg); "
                         f"the start-up peak from the steady state is {r.roll_peak[i]:.3f} "
                         "deg"))
    E = r.critical_modulus
    rows.append(_row(f"tethers of suitable stiffness: the modulus below which the rigid "
                     f"exact model's peaks are off by more than {RIGID_ERROR:.0%} (no drag)",
                     "suitable stiffness", {"lumped": E / 1e9}, "GPa",
                     "stiff enough at every modulus" if E == 0 else
                     "not at any modulus" if math.isnan(E) else
                     f"E above {E / 1e9:.2g} GPa, to a factor 1.04 (the mission's "
                     f"{m.youngs_modulus / 1e9:g} GPa)"))
    worst, bar = 0.0, 0.0
    for x, dx in ((r.peak_free, res["peak_free"]), (r.peak_drag, res["peak_drag"]),
                  (r.steady, res["steady"])):
        for j in range(2):
            rel = abs(x["exact"][j] / x["lumped"][j] - 1)
            if rel > worst:
                worst, bar = rel, dx[j] / abs(x["lumped"][j])
    holds = worst <= RIGID_ERROR and m.youngs_modulus > E
    rows.append(_row("releasing the assumptions has small effects for small librations and "
                     "tethers of suitable stiffness (Sec. II)", "small effects",
                     {"lumped": worst}, "largest relative error of the rigid exact model's "
                     "peak or steady angle [-]",
                     ("holds" if holds else "does not hold")
                     + f": the rigid exact model (the same gravity as the lumped tether) is "
                       f"off by up to {worst:.1%} (resolution {bar:.1%}; threshold "
                       f"{RIGID_ERROR:.0%}, {r.beads} beads per link)"))
    return rows


def _trend_rows(m: Mission, p) -> list[dict]:
    """Fig. 2's trends: max |alpha2| from rest over TREND_ORBITS orbits at the mission's
    e, with and without drag, at two eps_L (eps_m) around the mission's: the ratio of the
    larger value's amplitude to the smaller's."""
    rows = []
    for name, lo, hi, stated, grows in (
            ("eps_L", 0.02, 0.1, "increasing eps_L increases the pitch amplitudes", True),
            ("eps_m", *FIG2_EPS_M, "increasing eps_m decreases them (the opposite role)",
             False)):
        other = ("eps_m", [p.eps_m]) if name == "eps_L" else ("eps_L", [p.eps_L])
        for drag in (None, m):
            ratio, tumbled = {}, []
            for k in MODELS:
                r = parameter_map(p, (name, [lo, hi]), other, TREND_ORBITS, model=k,
                                  drag=drag)
                a = r["amax2"].ravel()
                ratio[k] = a[1] / a[0] if a[0] > 0 and not r["tumbled"].any() else math.nan
                if r["tumbled"].any():
                    tumbled.append(k)
            want = 1 + TREND_BAND if grows else 1 - TREND_BAND
            if drag is None and p.e == 0:
                verdict = "does not apply: without drag a circular orbit does not excite"
            else:
                verdict = (_holds({k: ratio[k] > want if grows else ratio[k] < want
                                   for k in MODELS})
                           + f" (a trend: a change of more than {TREND_BAND:.0%})"
                           + (f"; {', '.join(tumbled)}: tumbles (no amplitude)" if tumbled
                              else ""))
            rows.append(_row(f"Fig. 2: {stated} ({'with' if drag else 'without'} drag)",
                             "> 1" if grows else "< 1", ratio,
                             f"max |alpha2| at {name} = {hi:g} / at {lo:g} [-]", verdict))
    return rows


def _drag_at_small_e(m: Mission, p) -> dict:
    """"Amplification of the drag effect at low eccentricity" (Sec. IV): the change drag
    makes to the perigee samples of alpha2 (max over 60 perigees of |with - without|) at
    e = 0.001 over that at e = 0.01."""
    effect = {}
    for k in MODELS:
        off, on = bifurcation_drag_pair(p, [0.001, 0.01], 60, m, model=k, flag_chaos=False)
        d = np.max(np.abs(on.states[:, :, 1] - off.states[:, :, 1]), axis=1)
        amp = np.max(np.abs(off.states[:, :, 1]), axis=1)
        # relative to the eccentricity excitation it rides on
        effect[k] = (d[0] / amp[0]) / (d[1] / amp[1]) if amp.all() and d[1] else math.nan
    return _row("drag's effect is amplified at low eccentricity (Fig. 1)", "> 1", effect,
                "drag's change / no-drag amplitude at e = 0.001 over at e = 0.01 [-]",
                _holds({k: effect[k] > 1 for k in MODELS}))
