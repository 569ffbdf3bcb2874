"""``tethermodel``: the model's results headless, for design reviews (CSV, JSON).

The commands that draw (``figure``, ``report``) are the dashboard's and join these in
:mod:`app.cli`, the console script; everything here runs on the base install."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from tqdm import tqdm

import tethermodel as tm

from . import review
from .atmosphere import ATMOSPHERES
from .files import OutputError, atomic, check_file, output_dir
from .params import RATIO_RANGE
from .review import DEFAULTS

DEG = 180 / math.pi
CHUNK_CASES = 256  # cases per engine batch of the batched commands (the bar's steps)
MAX_GRID = 100_000  # eccentricities of `bifurcation`, cells of `map` (then the engine's limit)


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # one clear line, exit 2, no usage dump
        raise CliError(message)


def bar(a, label: str, total: float, unit: str):
    """A tqdm progress bar on stderr, shown when stderr is a terminal or with --progress."""
    return tqdm(total=total, desc=label, unit=unit, file=sys.stderr, leave=True,
                disable=not (a.progress or sys.stderr.isatty()),
                bar_format="{desc}: {percentage:3.0f}%|{bar:20}| {n:.6g}/{total:.6g} {unit}"
                           " [{elapsed}<{remaining}]")


def orbit_bar(a, label: str, orbits: float):
    """(bar, callback): a bar counting orbits, fed with the true anomaly reached [rad]."""
    b = bar(a, label, orbits, "orbits")

    def update(theta: float) -> None:
        b.update(round(theta / (2 * math.pi), 3) - b.n)

    return b, update


def batches(a, label: str, values: np.ndarray, per_case: int, run):
    """``run(chunk)`` over chunks of ``values`` (about CHUNK_CASES cases each), with a bar
    counting the cases; returns the list of results. Cases are independent in the engine,
    so chunking changes no bit of a result."""
    n = max(1, -(-values.size * per_case // CHUNK_CASES))
    out = []
    with bar(a, label, values.size * per_case, "cases") as b:
        for chunk in np.array_split(values, min(n, values.size)):
            out.append(run(chunk))
            b.update(chunk.size * per_case)
    return out


def _common_options() -> dict[str, tuple[str, dict]]:
    """The options the commands share, each declared once: option -> (its group, the
    keywords of ``add_argument``). Defaults are the review's (tethermodel.review.DEFAULTS,
    the dashboard's) or, for the mission options, None (tethermodel.Mission's defaults
    unless given)."""
    d = SimpleNamespace(**DEFAULTS, model=DEFAULTS["models"][0])
    system = {
        "--eps-m": dict(type=float, default=d.eps_m, help=f"mass ratio m2/m1 (default {d.eps_m})"),
        "--eps-L": dict(type=float, default=d.eps_L, help=f"length ratio L2/L1 ({d.eps_L})"),
        "-e": dict(type=float, default=d.e, help=f"eccentricity ({d.e})"),
        "-H": dict(type=float, default=d.H,
                   help=f"scale height of the exponential atmosphere [km] ({d.H})"),
        "--model": dict(default=d.model, choices=tm.MODELS,
                        help=f"model ({d.model}; the figures and the report draw the Note's "
                             "beside it where they discuss its claims)"),
        "--drag": dict(action=argparse.BooleanOptionalAction, default=d.drag,
                       help="atmospheric drag (default on, as in the dashboard)"),
        "--atmosphere": dict(default=d.atmosphere, choices=tuple(ATMOSPHERES)),
        "--probe-altitude": dict(type=float, default=d.probe_altitude,
                                 help=f"lower probe perigee altitude [km] ({d.probe_altitude}); "
                                      "tether 100 km"),
    }
    mission = {opt: dict(type=str if opt == "--date" else float, default=None,
                         help=f"{help_}{' [' + unit + ']' if unit else ''}")
               for opt, (_, unit, help_) in MISSION_OPTIONS.items()}
    output = {"--json": dict(action="store_true", help="machine-readable output"),
              "--progress": dict(action="store_true",
                                 help="progress bar on stderr even when it is not a terminal")}
    groups = (("system (the dashboard's controls and defaults, tethermodel.review)", system),
              ("mission (SI; tethermodel.Mission's defaults unless given)", mission),
              ("output", output))
    return {opt: (title, kw) for title, opts in groups for opt, kw in opts.items()}


def _dest(opt: str) -> str:
    """The attribute of an option ('--eps-m' -> 'eps_m', '-e' -> 'e')."""
    return opt.lstrip("-").replace("-", "_")


def add_common(p: argparse.ArgumentParser, models: tuple[str, ...], refused) -> None:
    """The shared options a command reads, ``--model`` choosing from ``models``; the
    ``refused`` ones (those it would ignore: :data:`NOT_APPLICABLE`, and the lumped
    tether's for a command without it) keep their default in the namespace (the commands'
    code reads them) and are refused on its command line by :func:`main`, with the
    reason."""
    groups: dict[str, object] = {}
    for opt, (title, kw) in _common_options().items():
        if opt in refused:
            p.set_defaults(**{_dest(opt): kw.get("default")})
            continue
        if title not in groups:
            groups[title] = p.add_argument_group(title)
        groups[title].add_argument(opt, **({**kw, "choices": models} if opt == "--model"
                                           else kw))


def nonlinear(a) -> str:
    """``--model`` for a command that needs a nonlinear model (refused otherwise)."""
    if a.model not in tm.NONLINEAR_MODELS:
        raise CliError(f"--model {a.model} does not apply to '{a.cmd}': it needs one of "
                       f"{', '.join(tm.NONLINEAR_MODELS)}")
    return a.model


# the common options' ranges in their own units (the model's domain: tethermodel.Params'
# ratios, Mission's eccentricity and lower-probe altitude, the exponential air's H),
# checked before the inputs are built so that a message names the option, not a field
OPTION_RANGES = {"eps_m": ("--eps-m", "", RATIO_RANGE), "eps_L": ("--eps-L", "", RATIO_RANGE),
                 "e": ("-e", "", (0.0, 1.0)), "H": ("-H", "km", (1.0, 100.0)),
                 "probe_altitude": ("--probe-altitude", "km", (90.0, 1900.0))}


def check_options(a) -> None:
    """The shared options within the model's domain, named as the option, in its unit."""
    for field, (opt, unit, (lo, hi)) in OPTION_RANGES.items():
        closed = field in ("H", "probe_altitude")
        tm.params.check_range(f"{opt}{' [' + unit + ']' if unit else ''}", getattr(a, field),
                              lo, hi, lo_open=field not in ("e", "H", "probe_altitude"),
                              hi_open=not closed)


# option -> (Mission field or NRLMSIS field, unit, help); the space weather only with
# --atmosphere nrlmsis. Each value is taken in the unit shown and converted to SI here.
MISSION_OPTIONS = {
    "--m1": ("m1", "kg", "upper probe mass (200)"),
    "--orbiter-mass": ("M", "kg", "orbiter mass (90000)"),
    "--tether-length": ("length", "km", "total tether length L1 + L2 (100)"),
    "--tether-diameter": ("tether_diameter", "mm", "tether diameter (1)"),
    "--cd-tether": ("cd_tether", "", "tether drag coefficient (2.2)"),
    "--cd-probe": ("cd_probe", "", "probe drag coefficient (2.2)"),
    "--area1": ("area1", "m^2", "upper probe frontal area (0.5; the lower's scales as "
                "eps_m^(2/3))"),
    "--tether-density": ("tether_density", "kg/m^3", "tether material density, the lumped "
                         "tether's (simulate and study --model lumped, figure, report; 970, "
                         "polyethylene fibre)"),
    "--youngs-modulus": ("youngs_modulus", "GPa", "tether axial modulus, the lumped tether's "
                         "(110)"),
    "--damping-ratio": ("damping_ratio", "", "tether Kelvin-Voigt damping as the probes' "
                        "bounce damping ratio, the lumped tether's (0.05)"),
    "--inclination": ("inclination", "deg", "orbit inclination, for the lumped tether's "
                      "rotating air (0)"),
    "--f107": ("f107", "sfu", "NRLMSIS daily F10.7 (150)"),
    "--f107a": ("f107a", "sfu", "NRLMSIS 81-day mean F10.7 (150)"),
    "--ap": ("ap", "", "NRLMSIS daily Ap (4)"),
    "--date": ("date", "", "NRLMSIS UTC date and time, ISO 8601 (2020-03-20T12:00)"),
}
SI = {"km": 1e3, "mm": 1e-3, "GPa": 1e9, "deg": math.pi / 180}
# options only the lumped-mass model reads (simulate or study --model lumped); refused
# elsewhere
LUMPED_OPTIONS = ("--tether-density", "--youngs-modulus", "--damping-ratio", "--inclination",
                  "--beads", "--grading", "--rotating-air", "--beta1-0", "--beta2-0",
                  "--steps-per-orbit")
LUMPED_COMMANDS = ("simulate", "study")  # the commands with --model lumped
SPACE_WEATHER = ("--f107", "--f107a", "--ap", "--date")
DRAG_OPTIONS = ("--tether-diameter", "--cd-tether", "--cd-probe", "--area1", *SPACE_WEATHER)


def _given(a) -> dict:
    """The mission options given: option -> value in SI."""
    out = {}
    for opt, (_, unit, _) in MISSION_OPTIONS.items():
        v = getattr(a, opt[2:].replace("-", "_"))
        if v is not None:
            out[opt] = v if opt == "--date" else v * SI.get(unit, 1.0)
    return out


def _mission(a) -> tm.Mission:
    """The Mission of the command line: the dashboard's inputs with the mission options
    given (validated: a bad value raises ValueError naming it)."""
    check_options(a)
    m = review.mission(a.eps_m, a.eps_L, a.e, a.H, a.atmosphere, a.probe_altitude)
    given = _given(a)
    if not a.drag and (ignored := [o for o in DRAG_OPTIONS if o in given]):
        raise CliError(f"{ignored[0]} does not apply with --no-drag: it sets the drag")
    weather = {MISSION_OPTIONS[o][0]: given.pop(o) for o in SPACE_WEATHER if o in given}
    fields = {MISSION_OPTIONS[o][0]: v for o, v in given.items()}
    if "length" in fields:  # the lower probe stays at --probe-altitude
        fields["perigee_altitude"] = a.probe_altitude * 1e3 + fields["length"]
    if weather:
        if a.atmosphere != "nrlmsis":
            raise CliError(f"--{next(iter(weather)).replace('_', '-')} applies to "
                           "--atmosphere nrlmsis only")
        fields["atmosphere"] = _named(lambda: ATMOSPHERES["nrlmsis"](**weather), a)
    return _named(lambda: dataclasses.replace(m, **fields), a) if fields else m


def _named(build, a):
    """``build()``, its ValueError about a field restated for the option the user set (in
    the option's unit)."""
    try:
        return build()
    except ValueError as exc:
        for opt, (name, unit, _) in MISSION_OPTIONS.items():
            if str(exc).startswith(name + " "):
                value = getattr(a, opt[2:].replace("-", "_"))
                raise CliError(f"{opt} {value:g}{' ' + unit if unit else ''} is out of range "
                               f"({exc}, in SI)" if opt != "--date" else
                               f"--date {value!r}: {exc}") from None
        raise


def _params(a) -> tm.Params:
    return _mission(a).params()


def _drag(a):
    return _mission(a).drag() if a.drag else None


def json_value(v):
    """A value for strict JSON: numbers as float (NaN and infinities as null), lists and
    dicts item by item."""
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, str) or v is None:
        return v
    if isinstance(v, dict):
        return {str(k): json_value(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [json_value(x) for x in v]
    if isinstance(v, int | np.integer):
        return int(v)
    f = float(v)
    return f if math.isfinite(f) else None


def _write(a, rows: list[dict], stream) -> None:
    if a.json:  # valid JSON: NaN is not (json.loads of other languages refuse it)
        json.dump(json_value(rows), stream, indent=1, allow_nan=False)
        stream.write("\n")
    elif rows:
        w = csv.DictWriter(stream, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def emit(a, rows: list[dict], out=None) -> None:
    """rows as JSON (--json) or CSV, to stdout or to the file --out (written whole or not
    at all: tethermodel.files.atomic)."""
    if not out:
        _write(a, rows, sys.stdout)
        return
    with atomic(Path(out)) as tmp, open(tmp, "w", newline="") as stream:
        _write(a, rows, stream)


def cmd_modes(a) -> None:
    emit(a, tm.linear.modes_table(_params(a)))


def _out_first(a) -> None:
    """Refuse an unwritable --out before any work."""
    if getattr(a, "out", None):
        check_file(Path(a.out))


def cmd_simulate(a) -> None:
    _out_first(a)
    m = _mission(a)
    if a.model == "lumped":
        _simulate_lumped(a, m)
        return
    _reference_orbits(a)
    y0 = np.array([a.alpha1_0, a.alpha2_0, a.dalpha1_0, a.dalpha2_0]) / DEG
    if a.start == "steady":
        if not a.drag:
            raise CliError("--start steady needs drag: the equilibrium is the drag's")
        s = tm.steady_pitch(m, nonlinear(a))
        y0[:2] += (s.alpha1, s.alpha2)
    b, update = orbit_bar(a, "simulate", a.orbits)
    with b:
        r = tm.simulate(m.params(), a.orbits, model=a.model, drag=m.drag() if a.drag else None,
                        points_per_orbit=a.points_per_orbit, y0=tuple(y0), progress=update)
    minutes = m.time_since_perigee(r.theta) / 60
    unit = m.tension_unit
    # SI where a person reads: minutes (Kepler) beside the anomaly, deg, N; rates d/dtheta
    rows = [{"time_min": tm_, "orbits": t / (2 * math.pi), "theta_rad": t,
             "alpha1_deg": x1 * DEG, "alpha2_deg": x2 * DEG, "dalpha1_dtheta": d1,
             "dalpha2_dtheta": d2, "tension1_N": t1 * unit, "tension2_N": t2 * unit}
            for tm_, t, x1, x2, d1, d2, t1, t2 in zip(minutes, r.theta, r.alpha1, r.alpha2,
                                                      r.dalpha1, r.dalpha2, r.tension1,
                                                      r.tension2, strict=True)]
    emit(a, rows, a.out)
    if r.slack or r.tumbled:
        print(f"tethermodel: warning: slack tether at theta = {r.slack_at}, tumbled at theta = "
              f"{r.tumbled_at}", file=sys.stderr)


def _simulate_lumped(a, m: tm.Mission) -> None:
    """``simulate --model lumped``: the lumped-mass chain's history (tethermodel.lumped), SI."""
    from tethermodel import lumped

    angles = (a.alpha1_0, a.alpha2_0, a.dalpha1_0, a.dalpha2_0)
    beta = (a.beta1_0 or 0.0, a.beta2_0 or 0.0)  # (None: not given)
    if a.start == "steady" and (any(angles) or any(beta)):
        raise CliError("--start steady with --model lumped starts at the equilibrium itself: "
                       "the initial angles apply to --start rest")
    start = "steady" if a.start == "steady" else ("rigid" if any(angles) else "rest")
    if start == "steady" and not a.drag:
        raise CliError("--start steady needs drag: the equilibrium is the drag's")
    ppo = a.points_per_orbit
    spo = a.steps_per_orbit or ppo * max(1, -(-lumped.STEPS_PER_ORBIT // ppo))
    grading = lumped.GRADING if a.grading is None else a.grading
    beads = lumped.BEADS if a.beads is None else a.beads

    def run(n: int):
        return lumped.simulate(m, a.orbits, beads=n, grading=grading, start=start,
                               y0=tuple(np.array(angles) / DEG) if start == "rigid"
                               else (0, 0, 0, 0),
                               beta0=(beta[0] / DEG, beta[1] / DEG), drag=a.drag,
                               rotating_air=bool(a.rotating_air), steps_per_orbit=spo,
                               points_per_orbit=ppo)

    r = run(beads)
    period = 2 * math.pi / m.orbital_rate
    rows = []
    for i in range(r.t.size):
        row = {"time_min": r.t[i] / 60, "orbits": r.t[i] / period, "theta_rad": r.theta[i],
               "alpha1_deg": r.alpha1[i] * DEG, "alpha2_deg": r.alpha2[i] * DEG,
               "beta1_deg": r.beta1[i] * DEG, "beta2_deg": r.beta2[i] * DEG,
               "stretch1_m": r.stretch1[i], "stretch2_m": r.stretch2[i],
               "tension1_N": r.tension1[i], "tension2_N": r.tension2[i],
               "bow1_deg": r.bow1[i] * DEG, "bow2_deg": r.bow2[i] * DEG,
               "altitude1_km": r.altitude1[i], "altitude2_km": r.altitude2[i],
               "slack": int(np.any(r.slack_elements[i]))}
        row.update({f"tension_segment{j + 1}_N": v for j, v in enumerate(r.tension[i])})
        rows.append(row)
    emit(a, rows, a.out)
    if a.drag:  # the figures' discretisation error (docs/lumped.md Sec. 6)
        s = lumped.steady_figures(m, beads, grading)
        d = np.degrees(s.resolution)
        print(f"tethermodel: note: at {beads} beads per link the steady drag pitch is "
              f"alpha1 {np.degrees(s.alpha1):.3f} +/- {d[0]:.3f}, alpha2 "
              f"{np.degrees(s.alpha2):.3f} +/- {d[1]:.3f} deg and the bow at probe 1 "
              f"{np.degrees(s.bow):.2f} +/- {d[2]:.2f} deg (+/-: the larger change at half "
              f"and at twice the beads)", file=sys.stderr)
    # the run's own figures, each with the larger change at half and at twice the beads
    f, res = lumped.run_resolution(lambda n: r if n == beads else run(n), m, beads)
    for name, x, dx in zip(lumped.RUN_FIGURES, f, res, strict=True):
        if name.endswith("[rad]"):
            name, x, dx = name.replace("[rad]", "[deg]"), x * DEG, dx * DEG
        print(f"tethermodel: note: {name}: {x:.4g} +/- "
              + ("? (no neighbouring bead count runs)" if not np.isfinite(dx) else f"{dx:.2g}"),
              file=sys.stderr)
    if r.slack or r.tumbled:
        print(f"tethermodel: warning: slack segment at t = {r.slack_time} s, tumbled: "
              f"{r.tumbled}", file=sys.stderr)


def _reference_orbits(a) -> None:
    """Refuse more orbits than the scipy reference's budget surely holds (its evaluations
    per orbit at the most measured need) before any work."""
    from tethermodel.simulate import MAX_ORBITS

    tm.params.check_range("--orbits", a.orbits, 0.0, MAX_ORBITS, hi_open=False)


def cmd_strobe(a) -> None:
    _out_first(a)
    _reference_orbits(a)
    b, update = orbit_bar(a, "strobe", a.orbits)
    with b:
        s = tm.strobe(_params(a), a.orbits, model=a.model, drag=_drag(a), progress=update)
    emit(a, [{"perigee": k, "alpha1_deg": y[0] * DEG, "alpha2_deg": y[1] * DEG,
               "dalpha1_dtheta": y[2], "dalpha2_dtheta": y[3]} for k, y in enumerate(s)],
          a.out)


def _grid(name: str, n: int) -> int:
    return int(tm.params.check_range(name, n, 1, MAX_GRID, lo_open=False, hi_open=False))


def cmd_bifurcation(a) -> None:
    _out_first(a)
    lo = tm.params.check_range("--e-min", a.e_min, 0.0, 1.0, lo_open=False)
    tm.params.check_range("--e-max", a.e_max, lo, 1.0, lo_open=False)
    es = np.linspace(a.e_min, a.e_max, _grid("n_e", a.n_e))
    m = _mission(a)
    p, drag = m.params(), m if a.drag else None
    tm.engine.check_batch(es.size, a.orbits, tm.engine.steps_per_orbit(p, a.model),
                          drag=a.drag)
    parts = batches(a, "bifurcation", es, 1,
                    lambda chunk: tm.bifurcation(p, chunk, a.orbits, model=a.model, drag=drag))
    states = np.concatenate([b.states for b in parts])
    chaotic = np.concatenate([b.chaotic for b in parts])
    tumbled = np.concatenate([b.tumbled for b in parts])
    rows = [{"e": e, "perigee": k, "alpha1_deg": y[0] * DEG, "alpha2_deg": y[1] * DEG,
             "dalpha1_dtheta": y[2], "dalpha2_dtheta": y[3], "chaotic": bool(chaotic[i]),
             "tumbled": bool(tumbled[i])}
            for i, e in enumerate(es) for k, y in enumerate(states[i])]
    emit(a, rows, a.out)


def cmd_map(a) -> None:
    _out_first(a)
    n = _grid("n", a.n) if a.n * a.n <= MAX_GRID else _grid("n * n", a.n * a.n)
    xs, ys = np.linspace(*tm.maps.FIG2_EPS_M, n), np.linspace(*tm.maps.FIG2_EPS_L, n)
    m = _mission(a)
    p, drag = m.params(), m if a.drag else None
    tm.engine.check_batch(n * n, a.orbits, tm.engine.steps_per_orbit(p, a.model),
                          drag=a.drag)
    parts = batches(a, "map", ys, n, lambda rows: tm.parameter_map(
        p, ("eps_m", xs), ("eps_L", rows), a.orbits, model=a.model, drag=drag))
    r = {k: np.concatenate([part[k] for part in parts]) for k in ("amax1", "amax2", "tumbled")}
    rows = [{"eps_m": x, "eps_L": y, "amax1_deg": r["amax1"][j, i] * DEG,
             "amax2_deg": r["amax2"][j, i] * DEG, "tumbled": bool(r["tumbled"][j, i])}
            for j, y in enumerate(ys) for i, x in enumerate(xs)]
    emit(a, rows, a.out)


def cmd_steady(a) -> None:
    emit(a, tm.steady_table(_mission(a)))


def cmd_budget(a) -> None:
    import dataclasses

    m = _mission(a)
    tm.params.check_range("--floor-altitude [km]", a.floor_altitude, 90.0,
                          m.probe_perigee_altitude / 1e3, lo_open=False, hi_open=False)
    b = tm.drag_budget(m, nonlinear(a), isp=a.isp,
                       floor_altitude=a.floor_altitude * 1e3)
    units = {"probe_altitude": "km", "alpha1": "deg", "alpha2": "deg", "force_tether": "N",
             "force_probes": "N", "force": "N", "force_orbiter": "N",
             "delta_v_per_day": "m/s", "propellant_per_day": "kg", "decay_per_day": "km",
             "days_to_floor": "days"}
    emit(a, [{f"{k}_{units[k]}".replace("/", "_per_"): v
               for k, v in dataclasses.asdict(b).items()}])


def cmd_feasibility(a) -> None:
    m = _mission(a)
    for name in ("top", "bottom"):
        tm.params.check_range(f"--{name} [km]", getattr(a, name), 90.0, 2000.0,
                              lo_open=False, hi_open=False)
    f = tm.feasibility(m, nonlinear(a),
                       max_pitch_deg=a.max_pitch, min_tension_fraction=a.min_tension_fraction,
                       orbits=a.orbits, start=a.start, top=a.top * 1e3,
                       bottom=a.bottom * 1e3, step=a.step * 1e3)
    rows = [{"probe_altitude_km": r.probe_altitude, "alpha1_steady_deg": r.alpha1_steady,
             "alpha2_steady_deg": r.alpha2_steady, "peak1_deg": r.peak1, "peak2_deg": r.peak2,
             "swing1_deg": r.swing1, "swing2_deg": r.swing2,
             "probe1_min_km": r.altitude1[1], "probe1_max_km": r.altitude1[2],
             "probe2_min_km": r.altitude2[1], "probe2_max_km": r.altitude2[2],
             "T1_min_N": r.tension1[0], "T1_max_N": r.tension1[1], "T2_min_N": r.tension2[0],
             "T2_max_N": r.tension2[1], "passed": r.passed, "reason": r.reason}
            for r in f.rows]
    emit(a, rows)
    print(f"tethermodel: lowest passing altitude {f.lowest:g} km ({f.criterion})",
          file=sys.stderr)


def cmd_uncertainty(a) -> None:
    from tethermodel.uncertainty import METRICS, monte_carlo

    mc = monte_carlo(_mission(a), nonlinear(a), samples=a.samples, orbits=a.orbits,
                     density_sigma=a.density_sigma, cd_sigma=a.cd_sigma,
                     diameter_sigma=a.diameter_sigma, angle_sigma_deg=a.angle_sigma,
                     rate_sigma_deg=a.rate_sigma, start=a.start, seed=a.seed,
                     max_pitch_deg=a.max_pitch, min_tension_fraction=a.min_tension_fraction)
    rows = [{"quantity": what, "unit": unit, **dict(zip(("p5", "p50", "p95"),
                                                         mc.envelope(name), strict=True))}
            for name, (unit, what) in METRICS.items()]
    emit(a, rows)
    print(f"tethermodel: {mc.pass_fraction:.1%} of {mc.samples} samples pass "
          f"({mc.criterion})", file=sys.stderr)


def cmd_sensitivity(a) -> None:
    from tethermodel.uncertainty import sensitivities

    s = sensitivities(_mission(a), nonlinear(a))
    emit(a, [{"with_respect_to": name, "dalpha1_dln_deg": getattr(s, name)[0],
               "dalpha2_dln_deg": getattr(s, name)[1]}
              for name in ("density", "cd_tether", "cd_probe", "tether_diameter",
                           "scale_height")])
    print(f"tethermodel: at the steady pitch alpha1 = {s.alpha1:.3f} deg, alpha2 = "
          f"{s.alpha2:.3f} deg ({s.model} model); a 10% rise moves alpha by a tenth of the "
          "numbers", file=sys.stderr)


# a study's grid on the command line, in the units a person reads (the API's in SI)
STUDY_UNITS = {"probe_altitude": ("km", 1e3), "H": ("km", 1e3), "length": ("km", 1e3),
               "tether_diameter": ("mm", 1e-3), "alpha1_0": ("deg", 1 / DEG),
               "alpha2_0": ("deg", 1 / DEG), "dalpha1_0": ("deg/rad", 1 / DEG),
               "dalpha2_0": ("deg/rad", 1 / DEG)}


MAX_PRINTED_CASES = 100_000  # a study printed as CSV or JSON (larger ones go to a store)
MAX_UNSTORED_SECONDS = 600.0  # a study without a store (that a second run would resume)


def _grid_option(text: str, names=None, option: str = "--grid") -> tuple[str, np.ndarray]:
    """NAME=a,b,c or NAME=start:stop:count (evenly spaced, both ends in) as (name, SI
    values), NAME one of ``names`` (default a study's grid parameters)."""
    from tethermodel.studies import GRID

    names = tuple(GRID) if names is None else tuple(names)
    name, sep, spec = text.partition("=")
    if not sep or name not in names:
        raise CliError(f"{option} takes NAME=a,b,c or NAME=start:stop:count with NAME one of "
                       f"{', '.join(names)}; got {text[:60]!r}")
    try:
        if ":" in spec:
            lo, hi, count = spec.split(":")
            if not count.isdigit() or not 1 <= int(count) <= 100_000:
                raise ValueError
            values = np.linspace(float(lo), float(hi), int(count))
        else:
            values = np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise CliError(f"{option} {name}: values must be numbers a,b,c or start:stop:count "
                       f"(count 1-100000), got {spec[:60]!r}") from None
    return name, values * STUDY_UNITS.get(name, ("", 1.0))[1]


def _chunked(a, label: str, run):
    """``run(client, progress)``: a study or a design search in chunks, on the Dask cluster
    of --scheduler (or in this process, client None), with a bar counting the chunks."""
    client = None
    if a.scheduler:
        from dask.distributed import Client

        client = Client(a.scheduler, timeout=30)
    b = bar(a, label, 1, "chunks")
    try:
        with b:
            def update(done: int, total: int) -> None:
                b.total = total
                b.update(done - b.n)

            return run(client, update)
    finally:
        if client is not None:
            client.close()


def cmd_study(a) -> None:
    from tethermodel.studies import OUTPUTS

    if not a.grid:
        raise CliError("study needs at least one --grid NAME=...")
    grid = dict(_grid_option(g) for g in a.grid)
    if len(grid) != len(a.grid):
        raise CliError("--grid names a parameter twice")
    cases = math.prod(len(v) for v in grid.values())
    if not a.out and cases > MAX_PRINTED_CASES:
        raise CliError(f"the grid has {cases} cases; more than {MAX_PRINTED_CASES} go to a "
                       "store: give --out DIR.zarr")
    mission = _mission(a)
    seconds = tm.studies.estimate(grid, a.orbits, model=a.model, drag=a.drag, mission=mission)
    if not a.out and seconds > MAX_UNSTORED_SECONDS:
        raise CliError(f"the study is estimated at {seconds:.0f} s of one core; more than "
                       f"{MAX_UNSTORED_SECONDS:.0f} s goes to a store that a second run "
                       "resumes: give --out DIR.zarr")
    if seconds > 10:
        print(f"tethermodel: estimated {seconds:.0f} s of one core", file=sys.stderr)
    if a.out:
        output_dir(Path(a.out))  # (a store's folder: made now, or refused in one line)
    ds = _chunked(a, "study", lambda client, update: tm.study(
        grid, a.orbits, model=a.model, drag=a.drag, mission=mission, client=client,
        store=a.out, seed=a.seed, progress=update))
    if a.out:
        print(f"tethermodel: {ds.peak1.size} cases in {a.out} (Zarr)", file=sys.stderr)
        return
    flat = ds[list(OUTPUTS)].to_dataframe().reset_index()
    names = {n: f"{n}_{STUDY_UNITS[n][0].replace('/', '_per_')}" if n in STUDY_UNITS else n
             for n in grid}
    rows = []
    for r in flat.to_dict("records"):
        row = {names[n]: r[n] / STUDY_UNITS.get(n, ("", 1.0))[1] for n in grid}
        row.update({f"{k}_{u}".replace("/", "_per_") if u != "-" else k: r[k]
                    for k, (u, _) in OUTPUTS.items()})
        rows.append(row)
    emit(a, rows)


def _cli_name(name: str) -> str:
    """A design dimension's column name with its command-line unit."""
    return f"{name}_{STUDY_UNITS[name][0]}" if name in STUDY_UNITS else name


def cmd_design(a) -> None:
    from tethermodel.selection import DIMS, OUTPUTS, REQUIREMENTS, SPACE

    space = dict(_grid_option(g, DIMS, "--space") for g in a.space) if a.space else dict(SPACE)
    if a.space and len(space) != len(a.space):
        raise CliError("--space names a dimension twice")
    if a.store:
        output_dir(Path(a.store), "--store")
    km = {"target_altitude": a.target_altitude, "min_separation": a.min_separation}
    for name, v in km.items():
        if v is not None:
            tm.params.check_range(f"--{name.replace('_', '-')} [km]", v, 0.0, 2000.0)
    mission, model = _mission(a), nonlinear(a)
    ds = _chunked(a, "design", lambda client, update: tm.design(
        target_altitude=None if a.target_altitude is None else a.target_altitude * 1e3,
        min_separation=None if a.min_separation is None else a.min_separation * 1e3,
        max_pitch_deg=a.max_pitch, min_tension_fraction=a.min_tension_fraction,
        max_delta_v=a.max_delta_v, max_tether_mass=a.max_tether_mass, e_max=a.e_max,
        space=space, mission=mission, model=model, orbits=a.orbits,
        eccentricities=a.eccentricities, refine=a.refine, verify=a.verify, client=client,
        store=a.store, progress=update))
    names = [n for n in ds.peak1.dims]
    scale = {n: STUDY_UNITS.get(n, ("", 1.0))[1] for n in names}
    if a.json:
        axes = ds.boundary_axis.values.tolist()
        boundary = [{**{_cli_name(n): float(ds[f"boundary_{n}"][k]) / scale[n]
                        for n in names},
                     "axis": axes[k], "binding": str(ds.boundary_binding.values[k]),
                     "bracket": float(ds.boundary_width[k]) / scale[axes[k]]}
                    for k in range(ds.sizes["boundary"])]
        pareto = ds.pareto.values
        index = np.argwhere(pareto)
        front = [{_cli_name(n): float(ds[n].values[i]) / scale[n]
                  for n, i in zip(names, idx, strict=True)} for idx in index]
        out = {"criterion": ds.attrs["criterion"],
               "requirements": json.loads(ds.attrs["requirements"]),
               "designs": int(ds.feasible.size), "feasible": int(ds.feasible.sum()),
               "recommended": json.loads(ds.attrs["recommended"]) or None,
               "verification": json.loads(ds.attrs["verification"]) or None,
               "boundary": boundary, "pareto": front}
        emit_object(out, a.out)
    else:
        columns = [*OUTPUTS, *(v for v in ds.data_vars if v.startswith("margin_")),
                   "feasible", "binding", "pareto"]
        flat = ds[columns].to_dataframe().reset_index()
        units = {**{n: u for n, (u, _) in OUTPUTS.items()},
                 **{f"margin_{n}": REQUIREMENTS[n][0] for n in REQUIREMENTS}}
        rows = []
        for r in flat.to_dict("records"):
            row = {_cli_name(n): r[n] / scale[n] for n in names}
            row.update({f"{k}_{units[k]}".replace("/", "_per_").replace(" ", "_")
                        if units.get(k, "-") != "-" else k: r[k] for k in columns})
            rows.append(row)
        emit(a, rows, a.out)
    rec = json.loads(ds.attrs["recommended"])
    if rec:
        print(f"tethermodel: recommended eps_m = {rec['eps_m']:.4g}, eps_L = "
              f"{rec['eps_L']:.4g}, lower probe at {rec['probe_altitude']:.4g} km (binding: "
              f"{rec['binding']}); {int(ds.feasible.sum())} of {ds.feasible.size} designs "
              f"feasible ({ds.attrs['criterion']})", file=sys.stderr)
    else:
        print(f"tethermodel: no design of the space is feasible ({ds.attrs['criterion']})",
              file=sys.stderr)


def emit_object(obj: dict, out=None) -> None:
    """One JSON object (strict: NaN as null), to stdout or to the file ``out`` (whole or
    not at all)."""
    if not out:
        json.dump(json_value(obj), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
        return
    with atomic(Path(out)) as tmp, open(tmp, "w") as stream:
        json.dump(json_value(obj), stream, indent=1, allow_nan=False)
        stream.write("\n")


def cmd_claims(a) -> None:
    from tethermodel.claims import COLUMNS

    rows = tm.claims(_mission(a))
    emit(a, rows if a.json else [{k: r[k] for k in COLUMNS} for r in rows])


def parser(more=None, refusals: dict | None = None) -> Parser:
    """The command line's parser: the headless commands, and those ``more(add)`` adds (the
    figure and report commands of :mod:`app.cli`) with ``add(name, func, help, lumped=)``
    (lumped: the command takes the lumped tether's options); ``refusals``: the options
    each command would ignore, and why (default :data:`NOT_APPLICABLE`)."""
    refusals = NOT_APPLICABLE if refusals is None else refusals
    ap = Parser(prog="tethermodel", description="Dual-probe tether dynamics, headless.")
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=Parser)

    def add(name: str, func, help_: str, lumped: bool = False) -> Parser:
        p = sub.add_parser(name, help=help_, description=help_)
        lumped = lumped or name in LUMPED_COMMANDS
        refused = set(refusals.get(name, ((), ""))[0]) | (set() if lumped else
                                                          set(LUMPED_OPTIONS))
        add_common(p, (*tm.MODELS, "lumped") if name in LUMPED_COMMANDS else tm.MODELS,
                   refused)
        p.set_defaults(func=func, takes_lumped=lumped)
        return p

    add("modes", cmd_modes, "eigenfrequencies and mode shapes of every model at e = 0")
    p = add("simulate", cmd_simulate, "time history (CSV): angles, rates, tensions")
    p.add_argument("--orbits", type=float, default=10)
    p.add_argument("--points-per-orbit", type=int, default=100)
    p.add_argument("--start", choices=("rest", "steady"), default="rest",
                   help="released at rest, or at the drag equilibrium of a circular orbit at "
                        "this perigee (tethermodel.steady_pitch), as a slow deployment would")
    p.add_argument("--alpha1-0", type=float, default=0.0,
                   help="alpha1(0) [deg] (with --start steady: added to the equilibrium)")
    p.add_argument("--alpha2-0", type=float, default=0.0, help="alpha2(0) [deg] (likewise)")
    p.add_argument("--dalpha1-0", type=float, default=0.0,
                   help="initial rate d alpha1 / d theta [deg per rad of true anomaly]")
    p.add_argument("--dalpha2-0", type=float, default=0.0,
                   help="initial rate d alpha2 / d theta [deg per rad of true anomaly]")
    p.add_argument("--out", help="CSV/JSON file (default stdout)")
    lumped_group = p.add_argument_group(
        "lumped-mass model (--model lumped: tethermodel.lumped, docs/lumped.md)")
    lumped_group.add_argument("--beads", type=int, default=None,
                              help="interior beads per link (10)")
    lumped_group.add_argument("--grading", type=float, default=None,
                              help="link 1's top segment over its bottom one, segments "
                                   "shrinking toward each probe; 1: equal (default "
                                   "tethermodel.lumped.GRADING, 8)")
    lumped_group.add_argument("--rotating-air", action="store_const", const=True,
                              default=None,
                              help="the air rotates with the Earth (see --inclination)")
    lumped_group.add_argument("--beta1-0", type=float, default=None,
                              help="initial out-of-plane angle of link 1 [deg] (0)")
    lumped_group.add_argument("--beta2-0", type=float, default=None,
                              help="initial out-of-plane angle of link 2 [deg] (0)")
    lumped_group.add_argument("--steps-per-orbit", type=int, default=None,
                              help="time steps per orbit (default about "
                                   "tethermodel.lumped.STEPS_PER_ORBIT, a multiple of "
                                   "--points-per-orbit)")
    p = add("strobe", cmd_strobe, "states at every perigee passage")
    p.add_argument("--orbits", type=int, default=50)
    p.add_argument("--out")
    p = add("bifurcation", cmd_bifurcation, "perigee states vs e (the Note's Fig. 1)")
    p.add_argument("--e-min", type=float, default=0.0)
    p.add_argument("--e-max", type=float, default=0.02)
    p.add_argument("--n-e", type=int, default=50)
    p.add_argument("--orbits", type=int, default=60)
    p.add_argument("--out")
    p = add("map", cmd_map, "max |alpha| over (eps_m, eps_L) (the Note's Fig. 2)")
    p.add_argument("--n", type=int, default=16, help="grid points per axis")
    p.add_argument("--orbits", type=int, default=40)
    p.add_argument("--out")
    add("steady", cmd_steady, "steady drag pitch on a circular orbit, every formula")
    p = add("feasibility", cmd_feasibility,
            "altitude sweep of the lower probe against pitch and tension limits (SI)")
    p.add_argument("--max-pitch", type=float, default=20.0, help="largest |alpha| [deg] (20)")
    p.add_argument("--min-tension-fraction", type=float, default=0.2,
                   help="smallest tension over its steady value (0.2)")
    p.add_argument("--orbits", type=int, default=20)
    p.add_argument("--start", choices=("steady", "rest"), default="steady")
    p.add_argument("--top", type=float, default=150.0, help="sweep from [km] (150)")
    p.add_argument("--bottom", type=float, default=100.0, help="sweep to [km] (100)")
    p.add_argument("--step", type=float, default=2.0, help="sweep step [km] (2)")
    p = add("uncertainty", cmd_uncertainty, "Monte Carlo over air density, drag "
            "coefficients, tether diameter and release: 5/50/95% envelopes (SI)")
    p.add_argument("--samples", type=int, default=200)
    p.add_argument("--orbits", type=int, default=20)
    p.add_argument("--density-sigma", type=float, default=0.3,
                   help="std of ln(density factor) (0.3)")
    p.add_argument("--cd-sigma", type=float, default=0.1,
                   help="std of ln(drag coefficient factor), each coefficient (0.1)")
    p.add_argument("--diameter-sigma", type=float, default=0.05,
                   help="std of ln(tether diameter factor) (0.05)")
    p.add_argument("--angle-sigma", type=float, default=1.0,
                   help="std of each release angle's offset [deg] (1)")
    p.add_argument("--rate-sigma", type=float, default=1.0,
                   help="std of each release rate's offset [deg per rad of true anomaly] (1)")
    p.add_argument("--start", choices=("steady", "rest"), default="steady")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-pitch", type=float, default=20.0, help="largest |alpha| [deg] (20)")
    p.add_argument("--min-tension-fraction", type=float, default=0.2,
                   help="smallest tension as a fraction of the steady one (0.2)")
    p = add("study", cmd_study, "a parameter sweep or Monte Carlo on the engine, in process "
            "or on a Dask cluster; stored in Zarr with --out (resumable)")
    p.add_argument("--grid", action="append", default=[],
                   help="NAME=a,b,c or NAME=start:stop:count, repeatable; probe_altitude, H, "
                        "length [km], tether_diameter [mm], alpha*_0 [deg], dalpha*_0 [deg "
                        "per rad], sample (Monte Carlo indices), others as tethermodel.Mission")
    p.add_argument("--orbits", type=int, default=60)
    p.add_argument("--seed", type=int, default=0, help="seed of the sample draws (0)")
    p.add_argument("--out", help="Zarr store (a directory): written chunk by chunk, resumed "
                                 "when run again")
    p.add_argument("--scheduler", help="a Dask scheduler, tcp://HOST:8786 (default: this "
                                       "process)")
    p = add("design", cmd_design, "designs that meet requirements: the feasible region, its "
            "boundary, the Pareto front and a recommended design with its margins (SI)")
    r = p.add_argument_group("requirements (each optional; docs/design.md)")
    r.add_argument("--target-altitude", type=float, default=None,
                   help="the lower probe's perigee altitude in the drag equilibrium at or "
                        "below [km]")
    r.add_argument("--min-separation", type=float, default=None,
                   help="the probes' vertical separation in the drag equilibrium at or "
                        "above [km]")
    r.add_argument("--max-pitch", type=float, default=20.0,
                   help="peak |alpha1|, |alpha2| over the runs at or below [deg] (20)")
    r.add_argument("--min-tension-fraction", type=float, default=0.2,
                   help="each link's least tension over its steady value (0.2)")
    r.add_argument("--max-delta-v", type=float, default=None,
                   help="the orbiter's make-up delta-v at or below [m/s per day]")
    r.add_argument("--max-tether-mass", type=float, default=None,
                   help="the tether's mass at or below [kg]")
    r.add_argument("--e-max", type=float, default=0.0,
                   help="the runs' largest eccentricity: every e in [0, e_max] (0)")
    p.add_argument("--space", action="append", default=[],
                   help="NAME=start:stop:count or NAME=a,b,c, repeatable: eps_m, eps_L, "
                        "probe_altitude [km], m1 [kg], length [km], tether_diameter [mm] "
                        "(default eps_m=0.25:2:8, eps_L=0.01:0.25:8, "
                        "probe_altitude=110:150:9)")
    p.add_argument("--orbits", type=int, default=60, help="orbits of each run (60)")
    p.add_argument("--eccentricities", type=int, default=3,
                   help="runs per design, e evenly in [0, e_max] (3)")
    p.add_argument("--refine", type=int, default=5,
                   help="each boundary bracket narrowed to the grid step / 2^N (5: 1/32)")
    p.add_argument("--verify", action=argparse.BooleanOptionalAction, default=True,
                   help="re-run the recommended design alone, with the scipy reference and "
                        "the lumped tether (default on; tens of seconds)")
    p.add_argument("--out", help="CSV/JSON file (default stdout)")
    p.add_argument("--store", help="Zarr store of the evaluated designs (resumed when run "
                                   "again; other limits reuse it)")
    p.add_argument("--scheduler", help="a Dask scheduler, tcp://HOST:8786 (default: this "
                                       "process)")
    add("sensitivity", cmd_sensitivity, "d alpha / d ln x of the steady pitch for density, "
        "drag coefficients, tether diameter and scale height [deg]")
    p = add("budget", cmd_budget, "the orbiter's drag budget at the steady pitch (SI)")
    p.add_argument("--isp", type=float, default=300.0, help="specific impulse [s] (300)")
    p.add_argument("--floor-altitude", type=float, default=90.0,
                   help="lower-probe altitude that ends the uncompensated decay [km] (90)")
    add("claims", cmd_claims, "the Note's claims, each with the number that decides it")
    if more is not None:
        more(add)
    return ap


# options of the common group that a command would ignore, and why: refused, not ignored
MASSES = ("--m1", "--orbiter-mass")
NOT_APPLICABLE = {
    "modes": (("--model", "--drag", "--no-drag", "--atmosphere", "-H", "-e", *MASSES,
               *DRAG_OPTIONS),
              "it gives every model at e = 0 without drag"),
    "steady": (("--model", "--drag", "--no-drag", "-e", "--orbiter-mass"),
               "it gives every model with drag on a circular orbit"),
    "claims": (("--model", "--drag", "--no-drag", "--orbiter-mass"),
               "it checks each claim with the models and drag the claim is about"),
    "budget": (("--drag", "--no-drag", "-e"), "it is the drag on a circular orbit"),
    "feasibility": (("--drag", "--no-drag", "--orbiter-mass"),
                    "its runs are with drag (the orbiter's mass enters the budget only)"),
    "uncertainty": (("--drag", "--no-drag", "--orbiter-mass"),
                    "its runs are with drag (the orbiter's mass enters the budget only)"),
    "study": (("--orbiter-mass",), "the orbiter's mass enters the drag budget only"),
    "design": (("--drag", "--no-drag", "-e", "--eps-m", "--eps-L", "--probe-altitude"),
               "its runs are with drag at every e in [0, --e-max], over the --space given "
               "(eps_m, eps_L and probe_altitude are its dimensions)"),
    "sensitivity": (("--drag", "--no-drag", "-e", "--orbiter-mass"),
                    "it is the steady pitch with drag on a circular orbit"),
    **{cmd: (("--orbiter-mass",), "the orbiter's mass enters the drag budget only")
       for cmd in ("simulate", "strobe", "bifurcation", "map")},
}


def _refuse(a, extra: list[str], refusals: dict) -> None:
    """Refuse what the command's parser did not take (``extra``, as argparse leaves it),
    naming an option the command would ignore and why: given as ``--opt``, ``--opt=v`` or,
    for the one-letter options, ``-ev``."""
    cmd = a.cmd
    options, why = refusals.get(cmd, ((), ""))
    lumped_only = () if a.takes_lumped else LUMPED_OPTIONS
    for token in extra:
        for opt in (*options, *lumped_only):
            if token == opt or token.startswith(opt + "=") or (
                    len(opt) == 2 and token.startswith(opt) and not token.startswith("--")):
                reason = why if opt in options else "it applies to --model lumped only"
                raise CliError(f"{opt} does not apply to '{cmd}': {reason}")
    raise CliError(f"unrecognized arguments: {' '.join(extra)}")


def _refuse_lumped_only(a) -> None:
    """``simulate`` and ``study`` take the lumped model's options, for --model lumped only
    (each is None unless given)."""
    if a.model == "lumped":
        return
    for opt in LUMPED_OPTIONS:
        if getattr(a, _dest(opt), None) is not None:
            raise CliError(f"{opt} does not apply to '{a.cmd}': it applies to --model lumped "
                           "only")


# the commands that need an extra of the package (pyproject.toml), beyond the base install
EXTRAS = {"study": "studies", "design": "studies", "figure": "dashboard", "report": "dashboard"}


def main(argv: list[str] | None = None, more=None, refusals: dict | None = None) -> int:
    """Run the command line (with the commands ``more`` adds and their ``refusals``:
    :func:`parser`); returns the exit code (2 for bad input)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    refusals = NOT_APPLICABLE if refusals is None else refusals
    try:
        args, extra = parser(more, refusals).parse_known_args(argv)
        if extra:
            _refuse(args, extra, refusals)
        if args.cmd in LUMPED_COMMANDS:
            _refuse_lumped_only(args)
        args.func(args)
    except tm.IntegrationError as exc:  # name what the user set that makes it stiff
        print(f"tethermodel: error: {exc} (-e {args.e:g}"
              + (f", --drag with the lower probe at {args.probe_altitude:g} km and "
                 f"-H {args.H:g} km" if args.drag else "") + ")", file=sys.stderr)
        return 2
    except (CliError, OutputError, ValueError, TypeError) as exc:
        print(f"tethermodel: error: {exc}", file=sys.stderr)
        return 2
    except ModuleNotFoundError as exc:  # a command of an extra on the base install
        if args.cmd not in EXTRAS:
            raise
        print(f"tethermodel: error: '{args.cmd}' needs {exc.name}, which this install does "
              f"not have: pip install 'tethermodel[{EXTRAS[args.cmd]}]'", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader left (`| head`): no traceback, and none at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file the command reads or writes (its name, not a traceback)
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"tethermodel: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    return 0
