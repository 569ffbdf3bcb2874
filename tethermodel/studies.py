"""Studies (:func:`study`): parameter sweeps and Monte Carlo over many cases on the engine,
in process or on a Dask cluster, stored chunk by chunk in Zarr (docs/studies.md).

A study is a grid: parameter name -> values (:data:`GRID`). Its cases are the grid's
product, laid out in one flat order whose outermost dimensions are those that change the
density table (the scale height, the lower probe's altitude), and cut into chunks of one
fixed length: a chunk is one task (in process, or a Dask task) and one Zarr chunk of every
stored array. A chunk runs the cases that share a density table and a step count as one
engine batch (:func:`tethermodel.engine.run_batch`); a case's bits depend on nothing else,
so neither on the chunk length nor on where the chunk runs: the in-process and the
cluster studies are the same bits (tested).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import numpy as np

from . import lumped, models
from .atmosphere import Exponential
from .drag import Drag
from .engine import STEP_PHASE, case_seconds, run_batch, steps_per_orbit
from .mission import Mission
from .params import check_orbits, check_range, check_type
from .simulate import IntegrationError

DEG = 180 / math.pi
# grid parameter -> unit (SI at the edge; the angles of the release in rad, its rates per
# rad of true anomaly; "sample": a Monte Carlo sample index, its draws seeded)
GRID = {"eps_m": "-", "eps_L": "-", "e": "-", "m1": "kg", "length": "m",
        "tether_diameter": "m", "cd_tether": "-", "cd_probe": "-", "area1": "m^2",
        "H": "m", "probe_altitude": "m", "alpha1_0": "rad", "alpha2_0": "rad",
        "dalpha1_0": "-", "dalpha2_0": "-", "sample": "-"}
TABLE_DIMS = ("H", "probe_altitude")  # they change the density table: outermost
START = ("alpha1_0", "alpha2_0", "dalpha1_0", "dalpha2_0")
# per case: name -> (unit, meaning)
OUTPUTS = {"peak1": ("deg", "max |alpha1|"), "peak2": ("deg", "max |alpha2|"),
           "tension1_min": ("N", "min T1"), "tension1_max": ("N", "max T1"),
           "tension2_min": ("N", "min T2"), "tension2_max": ("N", "max T2"),
           "lyapunov": ("1/orbit", "finite-time Lyapunov exponent"),
           "tumbled": ("-", "|alpha| > 90 deg or diverged"),
           "slack": ("-", "a tension <= 0 at an engine step"),
           "chaotic": ("-", "lyapunov above the chaos threshold")}
FLAGS = ("tumbled", "slack", "chaotic")
# the Monte Carlo draws of a "sample" (as tethermodel.monte_carlo's): log-normal factors on
# the density, both drag coefficients and the tether diameter, normal release offsets
SIGMAS = {"density": 0.3, "cd": 0.1, "diameter": 0.05, "angle_deg": 1.0, "rate_deg": 1.0}
CHUNK_SECONDS = 1.0  # a chunk's estimated work on one core (Dask: 0.2-2 s per task)
MAX_CASES = 10_000_000
LUMPED = "lumped"  # the lumped-mass tether (tethermodel.lumped), case by case


@dataclass(frozen=True)
class Spec:
    """What a study computes (hashable, picklable: every task gets it)."""

    grid: tuple[tuple[str, tuple[float, ...]], ...]
    orbits: int
    model: str
    drag: bool
    mission: Mission
    seed: int
    sigmas: tuple[tuple[str, float], ...]
    states: bool

    @property
    def names(self) -> tuple[str, ...]:
        """The grid's dimensions in the user's order."""
        return tuple(n for n, _ in self.grid)

    @property
    def order(self) -> tuple[str, ...]:
        """The dimensions in the flat order of the cases: the table ones outermost."""
        return (tuple(n for n in self.names if n in TABLE_DIMS)
                + tuple(n for n in self.names if n not in TABLE_DIMS))

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape in the flat order."""
        values = dict(self.grid)
        return tuple(len(values[n]) for n in self.order)

    @property
    def cases(self) -> int:
        return int(np.prod(self.shape))

    def case(self, flat: int) -> tuple[Mission, np.ndarray, np.ndarray]:
        """The mission, release state (4,) and drag factors (density, C_D tether x
        diameter, C_D probes) of case ``flat``."""
        values = dict(self.grid)
        index = np.unravel_index(flat, self.shape)
        chosen = {n: values[n][i] for n, i in zip(self.order, index, strict=True)}
        m = self.mission
        fields = {k: v for k, v in chosen.items() if k in GRID and k not in (
            *START, *TABLE_DIMS, "sample")}
        if "H" in chosen:
            atm = m.atmosphere
            if not isinstance(atm, Exponential):
                raise ValueError("a study over H needs the exponential atmosphere")
            fields["atmosphere"] = dataclasses.replace(atm, H=chosen["H"])
        if fields:
            m = dataclasses.replace(m, **fields)
        if "probe_altitude" in chosen:
            m = m.with_probe_altitude(chosen["probe_altitude"])
        y0 = np.array([chosen.get(k, 0.0) for k in START])
        factors = np.ones(3)  # density, C_D tether, C_D probes (x diameter on the tether)
        if "sample" in chosen:
            s = dict(self.sigmas)
            rng = np.random.default_rng([self.seed, int(chosen["sample"])])
            z = rng.standard_normal(8)
            factors = np.exp([s["density"] * z[0], s["cd"] * z[1], s["cd"] * z[2]])
            factors[1] *= math.exp(s["diameter"] * z[3])
            y0 = y0 + np.r_[z[4:6] * s["angle_deg"], z[6:8] * s["rate_deg"]] / DEG
        return m, y0, factors

    def table_key(self, flat: int) -> tuple:
        """The density table's key of case ``flat`` (cases of one key share a batch)."""
        values = dict(self.grid)
        index = np.unravel_index(flat, self.shape)
        return tuple(values[n][i] for n, i in zip(self.order, index, strict=True)
                     if n in TABLE_DIMS)

    def case_seconds(self) -> float:
        """The costliest case's estimated work on one core [s]: the engine's cost model at
        the steps per orbit of the grid's fastest eps_L and largest e, its shadow included;
        the lumped model's by its measured cost per step."""
        if self.model == LUMPED:  # measured: 23 us per step with drag (taken as 25), 12 without
            return self.orbits * lumped.STEPS_PER_ORBIT * (25e-6 if self.drag else 12e-6)
        values = dict(self.grid)
        m, _, _ = self.case(0)
        eps_L = min(values.get("eps_L", (m.eps_L,)))
        e = max(values.get("e", (m.e,)))
        p = dataclasses.replace(m, eps_L=eps_L, e=e).params()
        per_case = 2 * case_seconds(steps_per_orbit(p, self.model), self.orbits, self.drag)
        # inverse-square gravity's stage calls the library (engine._stage_rates_exact)
        return per_case * (2 if models.get(self.model).gravity == "exact" else 1)

    def chunk(self) -> int:
        """Cases per chunk: CHUNK_SECONDS of :meth:`case_seconds`, between 16 and 4096
        (the lumped model's between 1 and 64)."""
        if self.model == LUMPED:
            return int(max(1, min(64, CHUNK_SECONDS / self.case_seconds())))
        return int(min(4096, max(16, CHUNK_SECONDS / self.case_seconds())))

    def to_json(self) -> str:
        """The spec as JSON (stored with the study; a resumed study must match it)."""
        return json.dumps({"grid": [[n, list(v)] for n, v in self.grid],
                           "orbits": self.orbits, "model": self.model, "drag": self.drag,
                           "mission": self.mission.to_json_dict(), "seed": self.seed,
                           "sigmas": dict(self.sigmas), "states": self.states})

    @classmethod
    def from_json(cls, text: str) -> Spec:
        """The spec stored with a study (validated as :func:`study` validates its
        arguments; ValueError when it is not one)."""
        try:
            d = json.loads(text)
            mission = Mission.from_json_dict(d["mission"])
            return _spec(dict(d["grid"]), d["orbits"], d["model"], d["drag"], mission,
                         d["seed"], d["sigmas"], d["states"])
        except (KeyError, TypeError, AttributeError, json.JSONDecodeError) as exc:
            raise ValueError(f"not a study's spec ({type(exc).__name__})") from None


def run_chunk(spec: Spec, lo: int, hi: int) -> dict:
    """Cases ``lo``..``hi`` of the flat order: {output: array (hi - lo,)} (and "states"
    (hi - lo, orbits + 1, 4) when asked for). A pure function of its arguments."""
    n = hi - lo
    out = _empty(spec, n)
    built = [spec.case(i) for i in range(lo, hi)]
    if spec.model == LUMPED:
        for k, (m, y0, f) in enumerate(built):
            _lumped_case(spec, m, y0, f, k, out)
        return out
    params = [b[0].params() for b in built]
    # one batch per density table, its step counts shared among the numba threads by the
    # engine's plan: a case runs on its own steps whatever its batch mates (its bits do not
    # depend on them: tests/test_engine.py)
    groups: dict = {}
    for k in range(n):
        groups.setdefault(spec.table_key(lo + k), []).append(k)
    for rows in groups.values():
        _batch(spec, [built[k] for k in rows], [params[k] for k in rows], rows, out)
    return out


def on_one_core(fn, *args):
    """``fn(*args)`` as a Dask task: on one numba thread (the cluster's parallelism is its
    tasks; a worker per core, ``dask worker --nthreads 1``). Several numba threads per task
    let the idle OpenMP threads of one worker spin and slow the other workers' tasks
    2.5-fold (measured with the per-orbit kernel calls of an earlier version,
    docs/performance.md)."""
    import numba

    numba.set_num_threads(1)
    return fn(*args)


def _batch(spec: Spec, built: list, params: list, rows: list[int], out: dict) -> None:
    """One engine batch of cases sharing a density table, written into ``out[rows]``."""
    missions = [b[0] for b in built]
    drags = [case_drag(m, f) for m, (_, _, f) in zip(missions, built, strict=True)] \
        if spec.drag else None
    y0 = np.array([b[1] for b in built])
    res, _ = run_batch(params, spec.orbits, model=spec.model, drags=drags, y0=y0,
                       tensions=True)
    for k, row in enumerate(rows):
        out["peak1"][row], out["peak2"][row] = res.amax[k] * DEG
        out["lyapunov"][row] = res.lyapunov[k]
        out["tumbled"][row], out["chaotic"][row] = res.tumbled[k], res.chaotic[k]
        if spec.states:
            out["states"][row] = res.states[k]
        lo, hi = res.tension_min[k] * missions[k].tension_unit, \
            res.tension_max[k] * missions[k].tension_unit
        if not np.all(np.isfinite(lo)):  # a diverged run
            continue
        out["tension1_min"][row], out["tension1_max"][row] = lo[0], hi[0]
        out["tension2_min"][row], out["tension2_max"][row] = lo[1], hi[1]
        out["slack"][row] = bool(lo.min() <= 0)


def lumped_mission(mission: Mission, factors) -> Mission:
    """A case's mission for the lumped tether: the drag factors (density, C_D tether x
    diameter, C_D probes) scale its drag coefficients, as :func:`case_drag` scales the rigid
    models' (the diameter's draw moves the drag only, not the tether's mass or stiffness)."""
    f = factors
    return dataclasses.replace(mission, cd_tether=mission.cd_tether * f[0] * f[1],
                               cd_probe=mission.cd_probe * f[0] * f[2])


def _lumped_case(spec: Spec, m: Mission, y0, factors, row: int, out: dict) -> None:
    """One case of a study of the lumped tether (:func:`tethermodel.lumped.simulate` from
    rest or the case's rigid state, POINTS outputs per orbit) into ``out[row]``; it has no
    chaos indicator (lyapunov NaN, chaotic False); a run that fails counts as tumbled, and a
    chain the integrator refuses (:class:`tethermodel.lumped.ChainRefused`) stays unfilled
    (NaN)."""
    try:
        r = lumped.simulate(lumped_mission(m, factors), spec.orbits, drag=spec.drag,
                            start="rigid" if np.any(y0) else "rest", y0=tuple(y0))
    except IntegrationError:
        out["tumbled"][row] = True
        return
    except lumped.ChainRefused:
        return
    out["peak1"][row] = np.max(np.abs(r.alpha1)) * DEG
    out["peak2"][row] = np.max(np.abs(r.alpha2)) * DEG
    for j, t in ((1, r.tension1), (2, r.tension2)):
        out[f"tension{j}_min"][row], out[f"tension{j}_max"][row] = t.min(), t.max()
    out["tumbled"][row], out["slack"][row] = r.tumbled, r.slack
    if spec.states:  # the outputs at each perigee
        every = lumped.POINTS_PER_ORBIT
        out["states"][row] = np.column_stack([r.alpha1, r.alpha2, r.dalpha1,
                                              r.dalpha2])[::every]


def case_drag(mission: Mission, factors) -> Drag:
    """The drag of a case: the mission's, its tether and probe coefficients scaled by the
    case's (density, C_D tether x diameter, C_D probes) factors (every force is
    proportional to them, so the density table is shared)."""
    d = mission.drag()
    f = factors
    return dataclasses.replace(d, bt=d.bt * f[0] * f[1], bp=d.bp * f[0] * f[2])


def _spec(grid: dict, orbits: int, model: str, drag: bool, mission: Mission | None,
          seed: int, sigmas: dict | None, states: bool) -> Spec:
    """A validated Spec (every name, value and size checked before any work)."""
    if not isinstance(grid, dict) or not grid:
        raise ValueError("grid must be a non-empty dict: parameter name -> values")
    if model != LUMPED:
        models.get(model)
    orbits = check_orbits(orbits)
    if mission is None:
        mission = Mission()
    check_type("mission", mission, Mission)
    entries = []
    for name, values in grid.items():
        if name not in GRID:
            raise ValueError(f"grid parameter must be one of {', '.join(GRID)}, got {name!r}")
        v = np.atleast_1d(np.asarray(values, dtype=float))
        if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)):
            raise ValueError(f"grid[{name!r}] must be a non-empty list of finite numbers")
        if np.unique(v).size != v.size:
            raise ValueError(f"grid[{name!r}] repeats a value")
        if name == "sample" and not np.all((v >= 0) & (v == np.round(v))):
            raise ValueError("grid['sample'] must be whole numbers >= 0 (sample indices)")
        entries.append((name, tuple(float(x) for x in v)))
    s = dict(SIGMAS)
    for k, x in (sigmas or {}).items():
        if k not in SIGMAS:
            raise ValueError(f"sigmas keys must be of {', '.join(SIGMAS)}, got {k!r}")
        s[k] = check_range(f"sigmas[{k!r}]", x, 0.0, 45.0, lo_open=False, hi_open=False)
    seed = int(check_range("seed", seed, 0, 2**63, lo_open=False))
    spec = Spec(tuple(entries), orbits, model, bool(drag), mission, seed,
                tuple(sorted(s.items())), bool(states))
    if spec.cases > MAX_CASES:
        raise ValueError(f"the grid has {spec.cases} cases; at most {MAX_CASES} per study")
    values = dict(spec.grid)
    # each dimension's ends, the others at both their ends together (2 d + 2 cases)
    ends = [tuple(0 for _ in spec.shape), tuple(s - 1 for s in spec.shape)]
    ends += [tuple((s - 1) * (i == j) for j, s in enumerate(spec.shape))
             for i in range(len(spec.shape))]
    ends += [tuple((s - 1) * (i != j) for j, s in enumerate(spec.shape))
             for i in range(len(spec.shape))]
    for corner in ends:
        flat = int(np.ravel_multi_index(corner, spec.shape))
        try:  # every corner of the grid builds (a bad value is named with its case)
            spec.case(flat)[0].params()
        except (ValueError, TypeError) as exc:
            case = ", ".join(f"{n} = {values[n][i]:g}" for n, i in zip(spec.order, corner,
                                                                         strict=True))
            raise ValueError(f"the grid's case {case}: {exc}") from None
    return spec


def estimate(grid: dict, orbits: int, *, model: str = "tidal", drag: bool = True,
             mission: Mission | None = None) -> float:
    """A study's estimated work on one core [s]: its cases times :meth:`Spec.case_seconds`
    (an upper estimate: every case at the costliest's steps), validated as :func:`study`
    validates its arguments."""
    spec = _spec(grid, orbits, model, drag, mission, 0, None, False)
    return spec.cases * spec.case_seconds()


def study(grid: dict, orbits: int, *, model: str = "tidal", drag: bool = True,
          mission: Mission | None = None, client=None, store: str | Path | None = None,
          seed: int = 0, sigmas: dict | None = None, states: bool = False,
          chunk: int | None = None, progress: Callable[[int, int], None] | None = None):
    """Run every case of ``grid`` for ``orbits`` orbits and gather the results.

    Parameters
    ----------
    grid : dict
        Parameter name (:data:`GRID`: fields of the Mission, ``H`` and ``probe_altitude``
        [m], the release ``alpha1_0`` ... [rad, -], ``sample``) -> values.
    orbits : int
    model : {"note", "tidal", "exact", "note-linear", "lumped"}
        "lumped": the lumped-mass tether, case by case (no chaos indicator: lyapunov NaN).
    drag : bool
    mission : Mission, optional
        The values of everything not on the grid (default ``Mission()``).
    client : dask.distributed.Client, optional
        Run the chunks as Dask tasks on its cluster (default: in this process).
    store : path, optional
        A Zarr store: each chunk is written when it finishes, and a study already there
        (the same spec) resumes, computing only its missing chunks.
    seed : int
        Seed of the ``sample`` draws (each sample's draws depend on it and its index only).
    sigmas : dict, optional
        Spreads of the draws (:data:`SIGMAS`: the logarithms' standard deviations of the
        density, drag-coefficient and diameter factors; release angles [deg] and rates [deg
        per rad of true anomaly]).
    states : bool
        Keep every case's perigee states too.
    chunk : int, optional
        Cases per chunk (a task, a Zarr chunk); default: about CHUNK_SECONDS of work by the
        engine's cost model.
    progress : callable, optional
        Called with (chunks done, chunks) as chunks finish.

    Returns
    -------
    xarray.Dataset
        One dimension per grid parameter (units in ``attrs``), the :data:`OUTPUTS` per
        case (and ``states``), the spec in ``attrs``.
    """
    spec = _spec(grid, orbits, model, drag, mission, seed, sigmas, states)
    k = spec.chunk() if chunk is None else int(check_range("chunk", chunk, 1, spec.chunk() * 64,
                                                           lo_open=False, hi_open=False))
    bounds = [(lo, min(lo + k, spec.cases)) for lo in range(0, spec.cases, k)]
    sink = _Memory(spec) if store is None else Store(
        store, spec.to_json(), _empty(spec, spec.cases), k, len(bounds),
        {"tethermodel": version("tethermodel"), "integrator": (
            f"trapezoidal rule, {lumped.STEPS_PER_ORBIT} steps per orbit (docs/lumped.md)"
            if spec.model == LUMPED else f"fixed-step RK8 (DOP853 tables), {STEP_PHASE} rad "
            "of the fastest mode per step, tensions at every step")})
    todo = [i for i in range(len(bounds)) if not sink.done(i)]
    done = len(bounds) - len(todo)
    if progress is not None:
        progress(done, len(bounds))
    if client is None:
        for i in todo:
            sink.write(i, *bounds[i], run_chunk(spec, *bounds[i]))
            done += 1
            if progress is not None:
                progress(done, len(bounds))
    else:
        from dask.distributed import as_completed

        tag = f"{hash(spec) & 0xffffffff:08x}"
        futures = {client.submit(on_one_core, run_chunk, spec, *bounds[i], pure=False,
                                 key=f"chunk-{i}-{tag}"): i for i in todo}
        for future in as_completed(futures):
            i = futures[future]
            sink.write(i, *bounds[i], future.result())
            done += 1
            if progress is not None:
                progress(done, len(bounds))
    return dataset(spec, sink.read())


class _Memory:
    """Results kept in memory (no store)."""

    def __init__(self, spec: Spec):
        self.data = _empty(spec, spec.cases)

    def done(self, i: int) -> bool:
        return False

    def write(self, i: int, lo: int, hi: int, result: dict) -> None:
        for name, v in result.items():
            self.data[name][lo:hi] = v

    def read(self) -> dict:
        return self.data


def _empty(spec: Spec, n: int) -> dict:
    """Unfilled results of ``n`` cases (NaN numbers, False flags)."""
    out = {name: np.full(n, np.nan) for name in OUTPUTS if name not in FLAGS}
    out.update({name: np.zeros(n, dtype=bool) for name in FLAGS})
    if spec.states:
        out["states"] = np.full((n, spec.orbits + 1, 4), np.nan)
    return out


class Store:
    """Results in a Zarr store: one array per output over the flat case order, chunked as
    the tasks are, and a ``done`` flag per chunk written after its data (a search killed
    between the two recomputes that chunk). A store holds one search: its ``spec`` (JSON)
    and chunk length must match to resume.

    Parameters
    ----------
    path : path
    spec : str
        The search's spec as JSON.
    empty : dict
        Output name -> its unfilled array over every case (NaN or False).
    k, chunks : int
        Cases per chunk, and chunks.
    meta : dict
        Further attributes to store (the versions, the integrator).
    """

    def __init__(self, path, spec: str, empty: dict, k: int, chunks: int, meta: dict):
        import zarr

        self.group = zarr.open_group(str(path), mode="a")
        if "spec" in self.group.attrs:
            if self.group.attrs["spec"] != spec or self.group.attrs["chunk"] != k:
                raise ValueError(f"{path} holds another study (its grid, model, orbits or "
                                 "mission differ): choose another store")
        else:
            for name, v in empty.items():
                self.group.create_array(name, shape=v.shape, dtype=v.dtype,
                                        chunks=(k, *v.shape[1:]),
                                        fill_value=False if v.dtype == bool else np.nan)
            self.group.create_array("done", shape=(chunks,), dtype=bool, chunks=(1,),
                                    fill_value=False)
            self.group.attrs.update({"spec": spec, "chunk": k, **meta})
        self._done = np.asarray(self.group["done"][:])

    def done(self, i: int) -> bool:
        return bool(self._done[i])

    def write(self, i: int, lo: int, hi: int, result: dict) -> None:
        for name, v in result.items():
            self.group[name][lo:hi] = v
        self.group["done"][i] = True
        self._done[i] = True

    def read(self) -> dict:
        return {name: np.asarray(self.group[name][:]) for name in self.group.array_keys()
                if name != "done"}


def dataset(spec: Spec, data: dict):
    """The results as an xarray Dataset in the user's dimension order."""
    import xarray as xr

    values = dict(spec.grid)
    perm = [spec.order.index(n) for n in spec.names]
    coords = {n: xr.Variable(n, np.asarray(values[n]), attrs={"units": GRID[n]})
              for n in spec.names}
    variables = {}
    for name, (unit, meaning) in OUTPUTS.items():
        v = data[name].reshape(spec.shape).transpose(perm)
        variables[name] = xr.Variable(spec.names, v, attrs={"units": unit,
                                                            "long_name": meaning})
    if spec.states:
        v = data["states"].reshape(*spec.shape, spec.orbits + 1, 4)
        v = v.transpose(*perm, len(perm), len(perm) + 1)
        variables["states"] = xr.Variable((*spec.names, "perigee", "state"), v, attrs={
            "units": "rad, rad, -, -", "long_name": "alpha1, alpha2, alpha1', alpha2' at "
                                                   "each perigee"})
    return xr.Dataset(variables, coords=coords, attrs={"spec": spec.to_json()})
