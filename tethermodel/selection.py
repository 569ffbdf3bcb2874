"""Design selection (:func:`design`): from requirements in SI to the feasible region, its
boundary, the Pareto front and a recommended design with its margins (docs/design.md).

A design is a point of the design space (:data:`DIMS`: eps_m, eps_L, the lower probe's
altitude, optionally m1, the tether's length and diameter; everything else is the base
mission's). Each design is evaluated once, whatever the requirements: its drag equilibrium
on a circular orbit at its perigee (a batched Newton solve on the engine's own right-hand
side), the steady tensions, the orbiter's drag budget, the tether's mass, and one run per
eccentricity of the :class:`Spec` from the drag equilibrium (the engine, with every step's
tensions). The requirements only read those outputs (:func:`margins`), so a changed limit
costs no new run. The feasible region's boundary is then located along each axis of the
grid between neighbours that differ, to a stated bracket.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from importlib.metadata import version
from pathlib import Path

import numpy as np

from . import engine, lumped, models
from .budget import DAY, steady_forces
from .eom import tensions_along
from .mission import LOWEST_PROBE_ALTITUDE, Mission
from .models import NONLINEAR_MODELS
from .params import check_orbits, check_range, check_type
from .simulate import IntegrationError, simulate
from .steady import steady_pitch
from .studies import Store, on_one_core

DEG = 180 / math.pi
# design-space dimension -> unit (SI, as the Mission's fields; probe_altitude: the lower
# probe's perigee altitude hanging straight, Mission.with_probe_altitude)
DIMS = {"eps_m": "-", "eps_L": "-", "probe_altitude": "m", "m1": "kg", "length": "m",
        "tether_diameter": "m"}
SPACE = {"eps_m": (0.25, 2.0, 8), "eps_L": (0.01, 0.25, 8),
         "probe_altitude": (110e3, 150e3, 9)}  # the default space: (lo, hi, count)
ECCENTRICITIES = 3  # runs per design: e = 0, ..., e_max evenly
CHUNK_SECONDS = 4.0  # a chunk's estimated work on one core: large batches (Dask: < 10 s)
REFINE = 5  # each boundary bracket narrowed to the grid step / 2^REFINE (1/32)
STRADDLE = 0.45  # the straddle's points sit this many tolerances either side of the estimate
# per design: name -> (unit, meaning)
OUTPUTS = {
    "alpha1_steady": ("deg", "alpha1 of the drag equilibrium, circular orbit at the perigee"),
    "alpha2_steady": ("deg", "alpha2 of the drag equilibrium"),
    "altitude": ("km", "lower probe's perigee altitude in the drag equilibrium"),
    "separation": ("km", "probes' vertical separation in the drag equilibrium, L2 cos a2"),
    "peak1": ("deg", "max |alpha1| over the runs from the drag equilibrium, every e"),
    "peak2": ("deg", "max |alpha2| over the runs, every e"),
    "tension_fraction": ("-", "least tension over its steady value, both links, every e"),
    "delta_v": ("m/s per day", "orbiter's make-up delta-v at the steady pitch"),
    "tether_mass": ("kg", "tether mass"),
    "equilibrium": ("-", "a drag equilibrium with |alpha| < 90 deg exists"),
    "tumbled": ("-", "a run tumbled (|alpha| > 90 deg) or diverged"),
}
FLAGS = ("equilibrium", "tumbled")
# requirement -> (unit, the output it limits, +1 a minimum / -1 a maximum, meaning)
REQUIREMENTS = {
    "target_altitude": ("km", "altitude", -1, "the lower probe's perigee altitude in the "
                        "drag equilibrium (the pitch raises it) at or below"),
    "min_separation": ("km", "separation", +1, "the probes' vertical separation in the drag "
                       "equilibrium at or above"),
    "max_pitch_deg": ("deg", "peak", -1, "max |alpha1|, |alpha2| over the runs from the drag "
                      "equilibrium at every e of the design at or below"),
    "min_tension_fraction": ("-", "tension_fraction", +1, "each link's least tension over "
                             "the runs, as a fraction of its steady value, at or above"),
    "max_delta_v": ("m/s per day", "delta_v", -1, "the orbiter's make-up delta-v per day at "
                    "the steady pitch at or below"),
    "max_tether_mass": ("kg", "tether_mass", -1, "the tether's mass at or below"),
}
STATIC = ("altitude", "separation", "delta_v", "tether_mass")  # read without a run
OBJECTIVES = ("altitude", "delta_v", "peak", "tether_mass")  # the Pareto front's, all lowered
NEWTON_STEPS = 30
NEWTON_TOL = 1e-13  # [rad], the last correction of an accepted root
RESIDUAL_TOL = 1e-9  # the accelerations' residual of an accepted root [-]


@dataclass(frozen=True)
class Requirements:
    """Science and engineering requirements, each optional (None: not required), in SI.

    Parameters
    ----------
    target_altitude : float, optional
        The lower probe's perigee altitude in the drag equilibrium at or below [m].
    min_separation : float, optional
        The probes' vertical separation in the drag equilibrium at or above [m].
    max_pitch_deg : float, optional
        Peak |alpha1|, |alpha2| over the runs at or below [deg]; default 20, as
        :func:`tethermodel.feasibility`.
    min_tension_fraction : float, optional
        Each link's least tension at or above this fraction of its steady value [-];
        default 0.2, as :func:`tethermodel.feasibility`.
    max_delta_v : float, optional
        The orbiter's make-up delta-v at or below [m/s per day].
    max_tether_mass : float, optional
        [kg].
    e_max : float
        The runs' largest eccentricity [-], in [0, 0.5]: every e in [0, e_max] is run.
    """

    target_altitude: float | None = None
    min_separation: float | None = None
    max_pitch_deg: float | None = 20.0
    min_tension_fraction: float | None = 0.2
    max_delta_v: float | None = None
    max_tether_mass: float | None = None
    e_max: float = 0.0

    def __post_init__(self) -> None:
        bounds = {"target_altitude": (LOWEST_PROBE_ALTITUDE, 2e6), "min_separation": (0, 1e6),
                  "max_pitch_deg": (0, 90), "min_tension_fraction": (0, 1),
                  "max_delta_v": (0, None), "max_tether_mass": (0, None)}
        for name, (lo, hi) in bounds.items():
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, check_range(name, v, lo, hi, lo_open=False,
                                                           hi_open=False))
        object.__setattr__(self, "e_max", check_range("e_max", self.e_max, 0.0, 0.5,
                                                      lo_open=False, hi_open=False))

    def limits(self) -> dict[str, float]:
        """The given requirements: name -> limit in its output's unit (REQUIREMENTS)."""
        scale = {"target_altitude": 1e-3, "min_separation": 1e-3}
        return {n: getattr(self, n) * scale.get(n, 1.0) for n in REQUIREMENTS
                if getattr(self, n) is not None}

    def meaning(self) -> dict[str, str]:
        """Each given requirement in words, with its limit."""
        return {n: f"{REQUIREMENTS[n][3]} {v:g} {REQUIREMENTS[n][0]}".replace(" -", "")
                for n, v in self.limits().items()}


@dataclass(frozen=True)
class Spec:
    """What a design search evaluates (hashable, picklable: every task gets it): the
    space's values, the runs' eccentricities and length, the model and the base mission.
    The requirements' limits are not part of it (they only read its outputs)."""

    dims: tuple[tuple[str, tuple[float, ...]], ...]
    es: tuple[float, ...]
    orbits: int
    model: str
    mission: Mission

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.dims)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for _, v in self.dims)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def grid_points(self, lo: int, hi: int) -> np.ndarray:
        """Designs ``lo``..``hi`` of the grid's flat (C) order, (hi - lo, dims)."""
        index = np.unravel_index(np.arange(lo, hi), self.shape)
        return np.column_stack([np.asarray(v)[i] for (_, v), i in zip(self.dims, index,
                                                                        strict=True)])

    def mission_at(self, point, e: float = 0.0) -> Mission:
        """The mission of a design (its dims' values, SI) at eccentricity ``e``; the lower
        probe's perigee stays where the design puts it."""
        values = dict(zip(self.names, (float(x) for x in point), strict=True))
        m = self.mission
        h = values.pop("probe_altitude", m.probe_perigee_altitude)
        m = replace(m, **values, e=e, perigee_altitude=h + values.get("length", m.length))
        return m

    def chunk(self) -> int:
        """Designs per chunk (a task, a Zarr chunk): about CHUNK_SECONDS by the engine's
        cost model for the costliest design."""
        values = dict(self.dims)
        fields = {"eps_L": min(values.get("eps_L", (self.mission.eps_L,)))}
        p = replace(self.mission, **fields, e=max(self.es)).params()
        steps = engine.steps_per_orbit(p, self.model)
        per_design = len(self.es) * engine.case_seconds(steps, self.orbits, drag=True)
        return int(min(4096, max(1, CHUNK_SECONDS / per_design)))

    def to_json(self) -> str:
        return json.dumps({"dims": [[n, list(v)] for n, v in self.dims], "es": list(self.es),
                           "orbits": self.orbits, "model": self.model,
                           "mission": self.mission.to_json_dict()})


def make_spec(space: dict | None, requirements: Requirements, orbits: int = 60,
              model: str = "tidal", mission: Mission | None = None,
              eccentricities: int = ECCENTRICITIES) -> Spec:
    """A validated Spec (every value and every corner of the space checked before work)."""
    models.get(model, NONLINEAR_MODELS)
    orbits = check_orbits(orbits)
    mission = Mission() if mission is None else mission
    check_type("mission", mission, Mission)
    n_e = int(check_range("eccentricities", eccentricities, 1, 16, lo_open=False,
                          hi_open=False))
    if n_e != eccentricities:
        raise ValueError(f"eccentricities must be a whole number, got {eccentricities!r}")
    space = dict(SPACE) if space is None else space
    if not isinstance(space, dict) or not space:
        raise ValueError("space must be a non-empty dict: dimension -> (lo, hi, count) or "
                         "a list of values")
    dims = []
    for name, spec in space.items():
        if name not in DIMS:
            raise ValueError(f"space dimension must be one of {', '.join(DIMS)}, got {name!r}")
        if isinstance(spec, tuple) and len(spec) == 3:
            lo, hi = (check_range(f"space[{name!r}] end", x, None, None) for x in spec[:2])
            count = int(check_range(f"space[{name!r}] count", spec[2], 1, 1000,
                                    lo_open=False, hi_open=False))
            values = np.linspace(lo, hi, count)
        else:
            values = np.atleast_1d(np.asarray(spec, dtype=float))
        if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
            raise ValueError(f"space[{name!r}] must be finite numbers")
        if np.unique(values).size != values.size:
            raise ValueError(f"space[{name!r}] repeats a value")
        dims.append((name, tuple(float(x) for x in np.sort(values))))
    es = tuple(float(x) for x in np.linspace(0.0, requirements.e_max, n_e)) \
        if requirements.e_max > 0 else (0.0,)
    out = Spec(tuple(dims), es, orbits, model, mission)
    if out.size * len(es) > 10_000_000:
        raise ValueError(f"the space has {out.size} designs x {len(es)} eccentricities; at "
                         "most 10,000,000 runs")
    for corner in np.ndindex(*(2,) * len(dims)):  # every corner builds (named if not)
        point = [v[-1] if c else v[0] for (_, v), c in zip(dims, corner, strict=True)]
        try:
            out.mission_at(point, max(es)).params()
        except (ValueError, TypeError) as exc:
            where = ", ".join(f"{n} = {x:g}" for n, x in zip(out.names, point, strict=True))
            raise ValueError(f"the space's design {where}: {exc}") from None
    return out


def steady_batch(missions: list[Mission], model: str) -> np.ndarray:
    """Drag equilibria (alpha1s, alpha2s) [rad] of many missions on circular orbits at
    their perigees, (n, 2), NaN where none with |alpha| < 90 deg exists.

    The equations are :func:`tethermodel.steady_pitch`'s (zero accelerations at zero rates),
    evaluated by the engine's own stages (:func:`tethermodel.engine.rates`) for every
    mission of one density table at once: Newton's method from zero pitch (its first step
    is the linearised equilibrium) with a central-difference Jacobian, NEWTON_STEPS at
    most; a root is accepted when its last correction is below NEWTON_TOL and its residual
    below RESIDUAL_TOL; the others go to :func:`tethermodel.steady_pitch` (scipy, with its
    continuation).
    """
    out = np.full((len(missions), 2), np.nan)
    groups: dict[float, list[int]] = {}
    for i, m in enumerate(missions):
        groups.setdefault(m.probe_perigee_altitude, []).append(i)
    for rows in groups.values():
        cm = [replace(missions[i], e=0.0) for i in rows]
        ps, ds = [m.params() for m in cm], [m.drag() for m in cm]
        x = np.zeros((len(rows), 2))  # the first step: the linear equilibrium
        n, h = len(rows), 1e-6
        done = np.zeros(n, dtype=bool)
        for _ in range(NEWTON_STEPS):
            y = np.zeros((5, n, 4))
            y[:, :, :2] = x
            y[1, :, 0] += h
            y[2, :, 0] -= h
            y[3, :, 1] += h
            y[4, :, 1] -= h
            r = engine.rates(ps * 5, 0.0, y.reshape(-1, 4), model=model,
                             drags=ds * 5)[:, 2:].reshape(5, n, 2)
            J = np.stack([(r[1] - r[2]) / (2 * h), (r[3] - r[4]) / (2 * h)], axis=-1)
            with np.errstate(all="ignore"):
                dx = np.linalg.solve(J, r[0][..., None])[..., 0]
            dx[~np.isfinite(dx)] = np.nan
            # a root is left as it is once accepted: its bits depend on no batch mate
            x = np.where(done[:, None], x, x - dx)
            done |= (np.max(np.abs(dx), axis=1) < NEWTON_TOL) & (
                np.max(np.abs(r[0]), axis=1) < RESIDUAL_TOL)
            if np.all(done | ~np.isfinite(x[:, 0])):
                break
        ok = done & np.all(np.abs(x) < np.pi / 2, axis=1)
        for k, i in enumerate(rows):
            if ok[k]:
                out[i] = x[k]
                continue
            try:
                out[i] = steady_pitch(cm[k], model)
            except ValueError:
                pass
    return out


def linear_growth(missions: list[Mission], pitch: np.ndarray, model: str) -> np.ndarray:
    """The largest real part of the eigenvalues of the motion linearised about each drag
    equilibrium ``pitch`` (n, 2) [rad] on its circular orbit at the perigee [per rad of
    true anomaly], (n,), NaN where ``pitch`` is. At e = 0 the equations do not depend on
    theta, so the linearisation is one constant 4 x 4 matrix: the Jacobian of the
    engine's own rates (:func:`tethermodel.engine.rates`) by central differences (step
    1e-6; without drag, a centre's eigenvalues come out within 1e-6 of the axis, tested)."""
    out = np.full(len(missions), np.nan)
    groups: dict[float, list[int]] = {}
    for i, m in enumerate(missions):
        if np.all(np.isfinite(pitch[i])):
            groups.setdefault(m.probe_perigee_altitude, []).append(i)
    h = 1e-6
    for rows in groups.values():
        cm = [replace(missions[i], e=0.0) for i in rows]
        ps, ds = [m.params() for m in cm], [m.drag() for m in cm]
        n = len(rows)
        y = np.zeros((9, n, 4))
        y[:, :, :2] = pitch[rows]
        for j in range(4):
            y[1 + 2 * j, :, j] += h
            y[2 + 2 * j, :, j] -= h
        r = engine.rates(ps * 9, 0.0, y.reshape(-1, 4), model=model,
                         drags=ds * 9).reshape(9, n, 4)
        J = np.stack([(r[1 + 2 * j] - r[2 + 2 * j]) / (2 * h) for j in range(4)], axis=-1)
        with np.errstate(all="ignore"):
            ok = np.all(np.isfinite(J), axis=(1, 2))
            out[np.array(rows)[ok]] = np.linalg.eigvals(J[ok]).real.max(axis=1)
    return out


def _steady_geometry(m: Mission, a1: float, a2: float) -> tuple[float, float]:
    """(the lower probe's perigee altitude, the probes' vertical separation) [km] with the
    links at the steady pitch a1, a2 [rad] (docs/drag.md Sec. 2)."""
    return ((m.perigee_altitude - m.L1 * math.cos(a1) - m.L2 * math.cos(a2)) / 1e3,
            m.L2 * math.cos(a2) / 1e3)


def _empty(n: int) -> dict:
    out = {name: np.full(n, np.nan) for name in OUTPUTS if name not in FLAGS}
    out.update({name: np.zeros(n, dtype=bool) for name in FLAGS})
    return out


def evaluate(spec: Spec, points, skip: Requirements | None = None) -> dict:
    """The :data:`OUTPUTS` of designs (n, dims) [SI, the spec's dims order]: a pure
    function of its arguments (a design's bits depend on no other design: the engine's
    batches are case by case, tests/test_engine.py). With ``skip`` (the boundary's
    location, which needs a design's verdict only): a design that fails one of its
    requirements read from the equilibrium alone (:data:`STATIC`) is not run (its peaks
    and tension NaN), and one that fails the pitch or tension limit at e_max is not run at
    the other eccentricities (its peaks and tension those at e_max). At e = 0 a design
    whose equilibrium is linearly stable (:func:`linear_growth` below one e-folding over
    the run) is not run either: a run released at an equilibrium of equations that do not
    depend on theta stays there, so its peaks are the steady angles and its least tensions
    the steady ones (tests hold this shortcut to the runs)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    n = len(points)
    out = _empty(n)
    base = [spec.mission_at(pt) for pt in points]
    pitch = steady_batch(base, spec.model)
    steady_t = np.full((n, 2), np.nan)
    for i, m in enumerate(base):
        out["tether_mass"][i] = m.tether_mass
        if not np.all(np.isfinite(pitch[i])):
            continue
        a1, a2 = pitch[i]
        out["equilibrium"][i] = True
        out["alpha1_steady"][i], out["alpha2_steady"][i] = a1 * DEG, a2 * DEG
        out["altitude"][i], out["separation"][i] = _steady_geometry(m, a1, a2)
        f = steady_forces(m, spec.model, (a1, a2))
        out["delta_v"][i] = (f.tether + f.probes) / m.M * DAY  # docs/drag.md Sec. 8
        steady_t[i] = f.tension1, f.tension2
    run = out["equilibrium"].copy()
    still = np.zeros(n, dtype=bool)
    if 0.0 in spec.es:
        growth = linear_growth(base, pitch, spec.model)
        still = growth * 2 * math.pi * spec.orbits < 1.0  # NaN: False
    if skip is not None:
        limits = {n: v for n, v in skip.limits().items() if REQUIREMENTS[n][1] in STATIC}
        for name, limit in limits.items():
            _, output, sense, _ = REQUIREMENTS[name]
            run &= ~(sense * (out[output] - limit) < 0)
    attempted = run.copy()
    peaks = np.zeros((n, 2))
    fraction = np.full(n, np.inf)
    # with skip, e_max first: a design it fails needs no other run
    passes = [spec.es] if skip is None or len(spec.es) == 1 else [spec.es[-1:], spec.es[:-1]]
    for es in passes:
        _runs(spec, points, pitch, steady_t, run, still, es, out, peaks, fraction)
        if skip is not None:
            run &= ~out["tumbled"]
            if skip.max_pitch_deg is not None:
                run &= np.max(peaks, axis=1) <= skip.max_pitch_deg
            if skip.min_tension_fraction is not None:
                run &= fraction >= skip.min_tension_fraction
    ran = attempted & ~out["tumbled"]
    out["peak1"][ran], out["peak2"][ran] = peaks[ran, 0], peaks[ran, 1]
    out["tension_fraction"][ran] = fraction[ran]
    return out


def _runs(spec: Spec, points: np.ndarray, pitch: np.ndarray, steady_t: np.ndarray,
          run: np.ndarray, still: np.ndarray, es, out: dict, peaks: np.ndarray,
          fraction: np.ndarray) -> None:
    """The runs of the designs ``run`` at eccentricities ``es`` from their equilibria
    ``pitch``, into ``out["tumbled"]``, ``peaks`` [deg] (the max so far) and ``fraction``
    (the least so far): one engine batch per density table (the lower probe's altitude),
    which shares its cases' step counts among the numba threads by its cost model. At
    e = 0 the designs ``still`` (a stable equilibrium) stay at their equilibria: no run."""
    groups: dict = {}
    for i in np.flatnonzero(run):
        for e in es:
            if e == 0.0 and still[i]:
                peaks[i] = np.maximum(peaks[i], np.abs(pitch[i]) * DEG)
                fraction[i] = min(fraction[i], 1.0)
                continue
            m = spec.mission_at(points[i], e)
            groups.setdefault(m.probe_perigee_altitude, []).append((i, m))
    for cases in groups.values():
        tumbled, amax, least = _group(spec, pitch, cases)
        for k, (i, m) in enumerate(cases):
            if tumbled[k]:
                out["tumbled"][i] = True
                continue
            peaks[i] = np.maximum(peaks[i], amax[k] * DEG)
            fraction[i] = min(fraction[i], least[k, 0] * m.tension_unit / steady_t[i, 0],
                              least[k, 1] * m.tension_unit / steady_t[i, 1])


def _group(spec: Spec, pitch: np.ndarray, cases: list) -> tuple:
    """One engine batch of runs (design index, mission) sharing a density table, from the
    drag equilibria ``pitch``, each at its own steps per orbit: (tumbled, peaks [rad],
    least tensions [m1 L1 mu / p^3], NaN for a tumbled case)."""
    ps = [m.params() for _, m in cases]
    ds = [m.drag() for _, m in cases]
    y0 = np.array([[*pitch[i], 0.0, 0.0] for i, _ in cases])
    res, _ = engine.run_batch(ps, spec.orbits, model=spec.model, drags=ds, y0=y0,
                              shadow=False, tensions=True)
    return res.tumbled, res.amax, np.where(res.tumbled[:, None], np.nan, res.tension_min)


def _chunk(spec: Spec, lo: int, hi: int) -> dict:
    """Designs ``lo``..``hi`` of the grid's flat order (a task)."""
    return evaluate(spec, spec.grid_points(lo, hi))


def margins(outputs: dict, requirements: Requirements, mission: Mission) -> dict:
    """Each given requirement's margin (in its unit; >= 0 where it holds) and its margin
    normalised by its limit (the altitude's by the scale height at the target, a factor e
    in the density), whether each design is feasible, and the requirement that binds it
    (the least normalised margin; "no drag equilibrium" or "tumbled" when it has no runs).

    Returns
    -------
    dict
        ``margin_<name>`` and ``relative_<name>`` arrays, ``feasible`` (bool) and
        ``binding`` (str), over the designs of ``outputs``.
    """
    peak = np.fmax(outputs["peak1"], outputs["peak2"])
    n = peak.shape
    out: dict = {}
    rel = []
    for name, limit in requirements.limits().items():
        _, output, sense, _ = REQUIREMENTS[name]
        value = peak if output == "peak" else outputs[output]
        margin = sense * (value - limit)
        if name == "target_altitude":
            scale = float(mission.atmosphere.scale_height(limit * 1e3)) / 1e3
        else:
            scale = limit if limit > 0 else 1.0
        out[f"margin_{name}"] = margin
        with np.errstate(over="ignore"):  # a limit near zero: an infinite relative margin
            relative = margin / scale
        out[f"relative_{name}"] = relative
        rel.append(relative)
    ran = outputs["equilibrium"] & ~outputs["tumbled"]
    binding = np.where(outputs["equilibrium"], "tumbled", "no drag equilibrium").astype(object)
    if rel:
        # a margin not known (the runs of a design that fails a static requirement are
        # skipped on the boundary, evaluate's ``skip``) binds nothing and fails the design
        R = np.stack(rel, axis=-1)
        known = np.where(np.isnan(R), np.inf, R)
        worst = np.min(known, axis=-1)
        names = np.array(list(requirements.limits()), dtype=object)
        binding = np.where(ran, names[np.argmin(known, axis=-1)], binding)
        out["feasible"] = ran & (worst >= 0) & ~np.any(np.isnan(R), axis=-1)
        out["worst"] = np.where(ran, np.where(np.any(np.isnan(R), axis=-1), -np.inf, worst),
                                -np.inf)
    else:
        out["feasible"] = ran.copy()
        out["worst"] = np.where(ran, np.inf, -np.inf)
        binding = np.where(ran, "", binding)
    out["binding"] = binding.reshape(n)
    return out


def pareto(objectives: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Non-dominated designs among ``candidates`` (bool, n) for ``objectives`` (n, k), all
    to be lowered: no other candidate is as low in every objective and lower in one."""
    front = np.zeros(len(objectives), dtype=bool)
    idx = np.flatnonzero(candidates)
    X = objectives[idx]
    for j, x in zip(idx, X, strict=True):
        dominated = np.any(np.all(X <= x, axis=1) & np.any(X < x, axis=1))
        front[j] = not dominated
    return front


def _run_points(spec: Spec, points: np.ndarray, client, k: int,
                skip: Requirements | None = None,
                between: Callable[[], None] | None = None) -> dict:
    """:func:`evaluate` of ``points`` in chunks of ``k``, on the cluster if there is one
    (in process, ``between`` called before each chunk)."""
    parts = [points[lo:lo + k] for lo in range(0, len(points), k)]
    if not parts:
        return _empty(0)
    if client is None:
        results = []
        for part in parts:
            if between is not None:
                between()
            results.append(evaluate(spec, part, skip))
    else:
        futures = [client.submit(on_one_core, evaluate, spec, part, skip, pure=False)
                   for part in parts]
        results = client.gather(futures)
    return {name: np.concatenate([r[name] for r in results]) for name in OUTPUTS}


def _least_margin(m: dict) -> np.ndarray:
    """The least known normalised margin of each design (>= 0 where it is feasible), NaN
    where none is known or the sign would mislead (a design with no runs, or one whose
    known margins all hold while its verdict is infeasible): the root-finding's function."""
    names = [k for k in m if k.startswith("relative_")]
    if not names:
        return np.where(m["feasible"], np.inf, np.nan)
    R = np.stack([m[k] for k in names], axis=-1)
    known = np.isfinite(R).any(axis=-1)
    g = np.min(np.where(np.isnan(R), np.inf, R), axis=-1)
    g = np.where(known & np.isfinite(g), g, np.nan)
    return np.where(~m["feasible"] & ~(g < 0), np.nan, g)


def _boundary(spec: Spec, requirements: Requirements, data: dict, feasible: np.ndarray,
              client, k: int, refine: int, between: Callable[[], None] | None = None) -> dict:
    """The feasible region's boundary: between each pair of grid neighbours (along one
    axis) of which one is feasible, the crossing along that axis to a bracket of the grid
    step / 2^refine. Each bracket is narrowed by one regula-falsi point on the least
    normalised margin, then by two points STRADDLE tolerances either side of the next
    estimate (a bracket within tolerance if the estimate is that close), then by
    bisection until it is within tolerance. Each point's binding requirement is that of
    the bracket's infeasible end."""
    grid = dict(spec.dims)
    m0 = margins(data, requirements, spec.mission)
    verdicts, g0 = m0["binding"], _least_margin(m0)
    lo_pts, hi_pts, axes, binding, g_in, g_out = [], [], [], [], [], []
    for a in range(len(spec.names)):
        if spec.shape[a] < 2:
            continue
        f = np.moveaxis(feasible, a, -1)
        flips = np.argwhere(f[..., :-1] != f[..., 1:])
        for idx in flips:
            i = list(idx[:-1])
            i.insert(a, int(idx[-1]))
            j = list(i)
            j[a] += 1
            i_in, i_out = (tuple(i), tuple(j)) if feasible[tuple(i)] else (tuple(j), tuple(i))
            lo_pts.append([grid[nm][q] for nm, q in zip(spec.names, i_in, strict=True)])
            hi_pts.append([grid[nm][q] for nm, q in zip(spec.names, i_out, strict=True)])
            binding.append(verdicts[i_out])
            g_in.append(g0[i_in])
            g_out.append(g0[i_out])
            axes.append(a)
    dims = len(spec.dims)
    inside = np.array(lo_pts, float).reshape(-1, dims)
    outside = np.array(hi_pts, float).reshape(-1, dims)
    axes = np.array(axes, dtype=int)
    binding = np.array(binding, dtype=object)
    g_in, g_out = np.array(g_in, float), np.array(g_out, float)
    rows = np.arange(len(axes))
    tol = np.abs(outside[rows, axes] - inside[rows, axes]) / 2.0**refine
    stage = np.zeros(len(axes), dtype=int)  # 0: regula falsi; 1: straddle; 2: bisection
    while True:
        width = np.abs(outside[rows, axes] - inside[rows, axes])
        active = np.flatnonzero(width > tol * (1 + 1e-9))
        if not active.size:
            break
        fractions = _fractions(stage[active], g_in[active], g_out[active],
                               width[active] / tol[active])
        owner = np.repeat(active, [len(f) for f in fractions])
        t = np.concatenate(fractions)
        points = inside[owner] + t[:, None] * (outside[owner] - inside[owner])
        m = margins(_run_points(spec, points, client, k, requirements, between),
                    requirements, spec.mission)
        ok, g = m["feasible"], _least_margin(m)
        at = 0
        for b, f in zip(active, fractions, strict=True):
            n = len(f)
            pts, oks, gs = points[at:at + n], ok[at:at + n], g[at:at + n]
            binds = m["binding"][at:at + n]
            at += n
            first_out = next((q for q in range(n) if not oks[q]), n)  # the lowest crossing
            if first_out > 0:
                inside[b], g_in[b] = pts[first_out - 1], gs[first_out - 1]
            if first_out < n:
                outside[b], g_out[b] = pts[first_out], gs[first_out]
                binding[b] = binds[first_out]
        stage[active] = np.minimum(stage[active] + 1, 2)
    return {"point": 0.5 * (inside + outside), "axis": axes, "binding": binding,
            "width": np.abs(outside[rows, axes] - inside[rows, axes])}


def _fractions(stage: np.ndarray, g_in: np.ndarray, g_out: np.ndarray,
               widths: np.ndarray) -> list[np.ndarray]:
    """The next points of each active bracket, as fractions of the way from its feasible
    end to its infeasible one (ascending), by its stage (see :func:`_boundary`), from the
    least normalised margins at its ends (``g_in`` >= 0 > ``g_out``; NaN: unknown) and its
    width in tolerances. A bracket with an end's margin unknown, or within three
    bisections of its tolerance, is bisected."""
    out = []
    for s, gi, go, w in zip(stage, g_in, g_out, widths, strict=True):
        t = gi / (gi - go) if np.isfinite(gi) and np.isfinite(go) and gi > go else np.nan
        if s == 2 or not np.isfinite(t) or w <= 8:
            out.append(np.array([0.5]))
        elif s == 0:
            out.append(np.array([min(max(t, 1 / w), 1 - 1 / w)]))
        else:
            d = STRADDLE / w
            c = min(max(t, d + 1 / w), 1 - d - 1 / w)
            out.append(np.array([c - d, c + d]))
    return out


def design(*, target_altitude: float | None = None, min_separation: float | None = None,
           max_pitch_deg: float | None = 20.0, min_tension_fraction: float | None = 0.2,
           max_delta_v: float | None = None, max_tether_mass: float | None = None,
           e_max: float = 0.0, space: dict | None = None, mission: Mission | None = None,
           model: str = "tidal", orbits: int = 60, eccentricities: int = ECCENTRICITIES,
           refine: int = REFINE, verify: bool = True, client=None,
           store: str | Path | None = None,
           progress: Callable[[int, int], None] | None = None):
    """Designs that meet the requirements, the boundary of their region, the Pareto front
    and a recommended design with its margin to every requirement (docs/design.md).

    Parameters
    ----------
    target_altitude, min_separation, max_pitch_deg, min_tension_fraction, max_delta_v,
    max_tether_mass, e_max :
        The requirements (:class:`Requirements`: [m], [m], [deg], [-], [m/s per day], [kg],
        [-]); None drops one.
    space : dict, optional
        Design dimension (:data:`DIMS`, SI) -> (lo, hi, count) or a list of values; default
        :data:`SPACE`. Everything else is ``mission``'s.
    mission : Mission, optional
        The base design (default ``Mission()``).
    model : {"tidal", "exact", "note"}
        Default the consistent model.
    orbits : int
        Length of each run from the drag equilibrium [orbits].
    eccentricities : int
        Runs per design, e evenly in [0, e_max] (one, e = 0, when e_max is 0).
    refine : int
        Each boundary bracket is narrowed to the grid step / 2^refine (:func:`_boundary`:
        regula falsi and bisection).
    verify : bool
        Re-run the recommended design alone, with the scipy reference integrator and with
        the lumped tether (:func:`verify`), into ``attrs["verification"]``.
    client : dask.distributed.Client, optional
        Evaluate the chunks as Dask tasks on its cluster.
    store : path, optional
        A Zarr store of the grid's designs, written chunk by chunk; a search already there
        (the same space, runs and mission) resumes. The requirements' limits are not part
        of it: a search with other limits reuses it.
    progress : callable, optional
        Called with (chunks done, chunks) as the grid's chunks finish.

    Returns
    -------
    xarray.Dataset
        Over the space's dimensions (units in ``attrs``): the :data:`OUTPUTS`, each
        requirement's ``margin_*`` and ``relative_*``, ``feasible``, ``binding`` and
        ``pareto``; over ``boundary``: the located boundary points (``boundary_<dim>``,
        ``boundary_axis``, ``boundary_binding``, ``boundary_width``); ``attrs``: the
        requirements in words, ``recommended`` and ``verification`` (JSON).
    """
    req = Requirements(target_altitude, min_separation, max_pitch_deg, min_tension_fraction,
                       max_delta_v, max_tether_mass, e_max)
    spec = make_spec(space, req, orbits, model, mission, eccentricities)
    refine = int(check_range("refine", refine, 0, 20, lo_open=False, hi_open=False))
    data = search(spec, client=client, store=store, progress=progress)
    return select(spec, req, data, refine=refine, verify=verify, client=client)


def search(spec: Spec, *, client=None, store: str | Path | None = None,
           progress: Callable[[int, int], None] | None = None) -> dict:
    """Every design of the spec's grid evaluated (:func:`evaluate`), chunk by chunk, in
    process or on ``client``'s cluster, into ``store`` if given (resumed): output name ->
    array over the grid (the spec's shape). No requirement enters it."""
    k = spec.chunk()
    bounds = [(lo, min(lo + k, spec.size)) for lo in range(0, spec.size, k)]
    sink = _Sink(spec, k, len(bounds), store)
    todo = [i for i in range(len(bounds)) if not sink.done(i)]
    done = len(bounds) - len(todo)
    if progress is not None:
        progress(done, len(bounds))
    if client is None:
        finished = ((i, _chunk(spec, *bounds[i])) for i in todo)
    else:
        from dask.distributed import as_completed

        tag = f"{hash(spec) & 0xffffffff:08x}"
        futures = {client.submit(on_one_core, _chunk, spec, *bounds[i], pure=False,
                                 key=f"design-{i}-{tag}"): i for i in todo}
        finished = ((futures[f], f.result()) for f in as_completed(futures))
    for i, result in finished:
        sink.write(i, *bounds[i], result)
        done += 1
        if progress is not None:
            progress(done, len(bounds))
    return {name: v.reshape(spec.shape) for name, v in sink.read().items()}


def select(spec: Spec, req: Requirements, data: dict, *, refine: int = REFINE,
           verify: bool = True, client=None, between: Callable[[], None] | None = None,
           part: int | None = None):
    """The verdicts of requirements ``req`` on a :func:`search`'s ``data``: margins, the
    Pareto front, the boundary located to the grid step / 2^refine (runs of its own), the
    recommended design and its verification, as :func:`design`'s Dataset. ``between``,
    if given, is called before each part of the boundary's runs (``part`` designs,
    default :meth:`Spec.chunk`): a caller's cancellation point, whatever it raises
    propagates."""
    m = margins(data, req, spec.mission)
    objectives = np.stack([data["altitude"], data["delta_v"],
                           np.fmax(data["peak1"], data["peak2"]), data["tether_mass"]],
                          axis=-1).reshape(-1, len(OBJECTIVES))
    front = pareto(objectives, m["feasible"].ravel()).reshape(spec.shape)
    edge = _boundary(spec, req, data, m["feasible"], client, part or spec.chunk(), refine,
                     between)
    recommended = _recommended(spec, req, data, m)
    checks = verify_design(spec, req, recommended, data) if verify and recommended else {}
    return _dataset(spec, req, data, m, front, edge, recommended, checks)


def _recommended(spec: Spec, req: Requirements, data: dict, m: dict) -> dict:
    """The feasible design of the grid with the largest least normalised margin (the one
    furthest, in the requirements' own scales, from every limit); {} when none is
    feasible."""
    if not np.any(m["feasible"]):
        return {}
    worst = np.where(m["feasible"], m["worst"], -np.inf)
    flat = int(np.argmax(worst))
    i = np.unravel_index(flat, spec.shape)
    point = spec.grid_points(flat, flat + 1)[0]
    mission = spec.mission_at(point)
    out = {n: float(getattr(mission, n)) for n in ("eps_m", "eps_L", "m1")}
    out["probe_altitude"] = mission.probe_perigee_altitude / 1e3  # [km]
    out["length"] = mission.length / 1e3  # [km]
    out["tether_diameter"] = mission.tether_diameter * 1e3  # [mm]
    out["point"] = [float(x) for x in point]
    out["outputs"] = {n: _plain(data[n][i]) for n in OUTPUTS}
    out["margins"] = {n: {"limit": lim, "unit": REQUIREMENTS[n][0],
                          "margin": float(m[f"margin_{n}"][i]),
                          "relative": float(m[f"relative_{n}"][i])}
                      for n, lim in req.limits().items()}
    out["binding"] = str(m["binding"][i])
    return out


def _plain(v):
    return bool(v) if isinstance(v, bool | np.bool_) else float(v)


def verify_design(spec: Spec, req: Requirements, recommended: dict, data: dict) -> dict:
    """The recommended design checked three ways, each with its margins.

    - ``engine``: re-evaluated alone (:func:`evaluate` of that design only); ``same`` when
      every output equals the grid's bit for bit.
    - ``reference``: the steady pitch by scipy's root (:func:`tethermodel.steady_pitch`)
      and the run at every e of the search by the adaptive DOP853 reference
      (:func:`tethermodel.simulate`, 200 points per orbit) with its tensions (an eccentric
      60-orbit run with drag costs it about 16 s).
    - ``lumped``: the lumped-mass tether at its default resolution
      (:mod:`tethermodel.lumped`): its steady pitch with the resolution estimate of
      :func:`tethermodel.lumped.steady_figures` (the altitude and separation margins), and
      the search's orbits at e_max from its static drag equilibrium, its peaks' error bar
      the change at half the beads, beside the rigid model's run over the same span
      (``rigid_span``; a 60-orbit lumped run costs 2-5 s). Chord angles stand for the
      links' pitch; the tensions are each link's top one.
    """
    point = np.array(recommended["point"])
    alone = evaluate(spec, point[None])
    flat = np.ravel_multi_index(tuple(int(np.searchsorted(v, x)) for (_, v), x in
                                      zip(spec.dims, point, strict=True)), spec.shape)
    same = all(np.array_equal(alone[n][0], data[n].ravel()[flat], equal_nan=True)
               for n in OUTPUTS)
    m0 = spec.mission_at(point)
    checks = {"engine": {"same": bool(same)}}
    checks["reference"] = _reference(spec, req, m0)
    checks["lumped"] = _lumped(spec, req, m0)
    return checks


def _judge(req: Requirements, mission: Mission, values: dict) -> dict:
    """Margins of one design's outputs (dict of scalars): name -> margin [unit]."""
    arrays = {n: np.atleast_1d(np.asarray(values.get(n, np.nan), dtype=float))
              for n in OUTPUTS if n not in FLAGS}
    arrays.update({n: np.atleast_1d(values.get(n, False)) for n in FLAGS})
    m = margins(arrays, req, mission)
    return {n: float(m[f"margin_{n}"][0]) for n in req.limits()}


def _reference(spec: Spec, req: Requirements, m0: Mission) -> dict:
    """The design by scipy: steady_pitch's root, simulate's DOP853 run at every e."""
    try:
        a1, a2 = steady_pitch(m0, spec.model)
    except ValueError:
        return {"equilibrium": False}
    ys = np.array([a1, a2, 0.0, 0.0])
    f = steady_forces(m0, spec.model, (a1, a2))
    steady_t = (f.tension1, f.tension2)
    peaks, fraction, tumbled = np.zeros(2), np.inf, False
    for e in spec.es:
        m = replace(m0, e=e)
        try:
            r = simulate(m.params(), spec.orbits, model=spec.model, y0=ys, drag=m.drag())
        except IntegrationError:
            tumbled = True
            break
        y = np.vstack([r.alpha1, r.alpha2, r.dalpha1, r.dalpha2])
        if np.max(np.abs(y[:2])) > np.pi / 2:
            tumbled = True
            break
        peaks = np.maximum(peaks, np.max(np.abs(y[:2]), axis=1) * DEG)
        t1, t2 = (np.asarray(t, float) * m.tension_unit
                  for t in tensions_along(spec.model, m.params(), r.theta, y, m.drag()))
        fraction = min(fraction, t1.min() / steady_t[0], t2.min() / steady_t[1])
    altitude, separation = _steady_geometry(m0, a1, a2)
    values = {"altitude": altitude, "separation": separation,
              "peak1": peaks[0] if not tumbled else np.nan,
              "peak2": peaks[1] if not tumbled else np.nan,
              "tension_fraction": fraction if not tumbled else np.nan,
              "delta_v": (f.tether + f.probes) / m0.M * DAY,
              "tether_mass": m0.tether_mass, "equilibrium": True, "tumbled": tumbled}
    return {"outputs": {n: _plain(v) for n, v in values.items()},
            "margins": _judge(req, m0, values)}


def _lumped(spec: Spec, req: Requirements, m0: Mission) -> dict:
    """The design with the lumped tether: its steady figures with their resolution, and
    the search's orbits at e_max from the chain's static drag equilibrium at the default
    beads and at half (the error bar), beside the rigid model's run over the same span."""
    e = max(spec.es)
    m = replace(m0, e=e)
    try:
        s = lumped.steady_figures(m0)
        runs = [lumped.simulate(m, spec.orbits, beads=b, start="steady",
                                steps_per_orbit=lumped.steps_for_drag(m, b))
                for b in (lumped.BEADS, lumped.BEADS // 2)]
    except (IntegrationError, ValueError) as exc:  # ChainRefused is a ValueError
        return {"error": str(exc)}
    a1, a2 = s.alpha1, s.alpha2
    peak = [float(np.max(np.abs(getattr(x, f"alpha{j}"))) * DEG) for x in runs
            for j in (1, 2)]
    frac = [min(x.tension1.min() / x.tension1[0], x.tension2.min() / x.tension2[0])
            for x in runs]
    values = {"alpha1_steady": a1 * DEG, "alpha2_steady": a2 * DEG,
              **dict(zip(("altitude", "separation"), _steady_geometry(m0, a1, a2),
                         strict=True))}
    span = {"peak1": peak[0], "peak2": peak[1], "tension_fraction": frac[0],
            "tumbled": bool(runs[0].tumbled)}
    res = s.resolution
    errors = {"alpha1_steady": res[0] * DEG, "alpha2_steady": res[1] * DEG,
              "altitude": (m0.L1 * abs(math.sin(a1)) * res[0]
                           + m0.L2 * abs(math.sin(a2)) * res[1]) / 1e3,
              "separation": m0.L2 * abs(math.sin(a2)) * res[1] / 1e3,
              "peak1": abs(peak[0] - peak[2]), "peak2": abs(peak[1] - peak[3]),
              "tension_fraction": abs(frac[0] - frac[1])}
    short = replace(spec, es=(e,))
    rigid = evaluate(short, np.array(_point_of(spec, m0))[None])
    steady_only = {n: values[n] for n in ("altitude", "separation")}
    return {"beads": lumped.BEADS, "e": e, "orbits": spec.orbits,
            "steady": {n: _plain(v) for n, v in values.items()},
            "span": {n: _plain(v) for n, v in span.items()},
            "rigid_span": {n: _plain(rigid[n][0]) for n in ("peak1", "peak2",
                                                            "tension_fraction")},
            "resolution": errors,
            "margins": {n: v for n, v in _judge(req, m0, {**steady_only, **span,
                                                           "equilibrium": True}).items()
                        if n in ("target_altitude", "min_separation") or not math.isnan(v)}}


def _point_of(spec: Spec, mission: Mission) -> list[float]:
    """The design-space point of a mission (the inverse of :meth:`Spec.mission_at`)."""
    return [mission.probe_perigee_altitude if n == "probe_altitude" else getattr(mission, n)
            for n in spec.names]


class _Sink:
    """The grid's outputs in memory, or in a Zarr store (:class:`tethermodel.studies.Store`)
    when one is given."""

    def __init__(self, spec: Spec, k: int, chunks: int, store):
        self.data = _empty(spec.size) if store is None else None
        self.store = None if store is None else Store(
            store, spec.to_json(), _empty(spec.size), k, chunks,
            {"tethermodel": version("tethermodel"), "kind": "design"})

    def done(self, i: int) -> bool:
        return self.store is not None and self.store.done(i)

    def write(self, i: int, lo: int, hi: int, result: dict) -> None:
        if self.store is not None:
            self.store.write(i, lo, hi, result)
            return
        for name, v in result.items():
            self.data[name][lo:hi] = v

    def read(self) -> dict:
        return self.data if self.store is None else self.store.read()


def _dataset(spec: Spec, req: Requirements, data: dict, m: dict, front: np.ndarray,
             edge: dict, recommended: dict, checks: dict):
    """The search as an xarray Dataset (units in attrs)."""
    import xarray as xr

    names = spec.names
    coords = {n: xr.Variable(n, np.asarray(v), attrs={"units": DIMS[n]}) for n, v in spec.dims}
    variables = {n: xr.Variable(names, data[n], attrs={"units": u, "long_name": meaning})
                 for n, (u, meaning) in OUTPUTS.items()}
    for n, limit in req.limits().items():
        unit = REQUIREMENTS[n][0]
        variables[f"margin_{n}"] = xr.Variable(names, m[f"margin_{n}"], attrs={
            "units": unit, "long_name": f"margin to {n} = {limit:g} (>= 0 holds)"})
        variables[f"relative_{n}"] = xr.Variable(names, m[f"relative_{n}"], attrs={
            "units": "-", "long_name": f"margin to {n} over its scale"})
    variables["feasible"] = xr.Variable(names, m["feasible"], attrs={"units": "-"})
    variables["binding"] = xr.Variable(names, m["binding"].astype(str), attrs={
        "long_name": "the requirement with the least normalised margin"})
    variables["pareto"] = xr.Variable(names, front, attrs={
        "long_name": f"feasible and non-dominated in {', '.join(OBJECTIVES)} (all lowered)"})
    for a, n in enumerate(names):
        variables[f"boundary_{n}"] = xr.Variable("boundary", edge["point"][:, a],
                                                 attrs={"units": DIMS[n]})
    variables["boundary_axis"] = xr.Variable("boundary", np.array(
        [names[a] for a in edge["axis"]], dtype=str))
    variables["boundary_binding"] = xr.Variable("boundary", edge["binding"].astype(str))
    variables["boundary_width"] = xr.Variable("boundary", edge["width"], attrs={
        "units": "the axis' unit", "long_name": "the boundary's final bracket"})
    attrs = {"spec": spec.to_json(), "model": spec.model, "orbits": spec.orbits,
             "eccentricities": json.dumps(list(spec.es)),
             "requirements": json.dumps(req.meaning()),
             "recommended": json.dumps(recommended),
             "verification": json.dumps(checks, default=float),
             "criterion": (f"{spec.model} model, {spec.orbits} orbits from the drag "
                           f"equilibrium at e = {', '.join(f'{e:g}' for e in spec.es)}: "
                           + "; ".join(req.meaning().values()))}
    return xr.Dataset(variables, coords=coords, attrs=attrs)


__all__ = ["DIMS", "OUTPUTS", "REQUIREMENTS", "Requirements", "Spec", "design", "evaluate",
           "make_spec", "margins", "pareto", "search", "select", "steady_batch",
           "verify_design"]
