"""The tethermodel command line (issue 6)."""

import csv
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tethermodel as tm
from app.cli import REFUSALS, main
from app.inputs import DEFAULT

EXE = str(Path(sys.executable).parent / "tethermodel")


def run(*args):
    r = subprocess.run([EXE, *args], capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


def test_modes_json_equals_api():
    code, out, _ = run("modes", "--eps-m", "0.7", "--eps-L", "0.1", "--json")
    assert code == 0
    rows = {r["model"]: r for r in json.loads(out)}
    p = DEFAULT.replace(eps_m=0.7, eps_L=0.1).params()  # the CLI's defaults: the dashboard's
    assert list(rows) == [*tm.MODELS, tm.linear.APPROXIMATION_ROW]  # one row per model
    for model in tm.MODELS:
        m = tm.modes(p, model)
        assert [rows[model]["omega1"], rows[model]["omega2"]] == list(m.omega)
        assert [rows[model]["ratio1"], rows[model]["ratio2"]] == list(m.ratio)


def test_simulate_csv_equals_api(tmp_path, capsys):
    assert main(["simulate", "--orbits", "2", "-e", "0.01", "--no-drag"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    p = DEFAULT.replace(e=0.01).params()
    r = tm.simulate(p, 2, model=DEFAULT.model, points_per_orbit=100)
    assert DEFAULT.model == "tidal"  # consistent physics by default (issue 16)
    assert len(rows) == r.theta.size
    np.testing.assert_allclose([float(x["alpha2_deg"]) for x in rows], np.degrees(r.alpha2),
                               rtol=1e-15)
    unit = DEFAULT.replace(e=0.01).mission().tension_unit
    np.testing.assert_allclose([float(x["tension1_N"]) for x in rows], r.tension1 * unit,
                               rtol=1e-15)
    assert {"time_min", "orbits", "dalpha1_dtheta", "tension2_N"} <= set(rows[0])
    # two orbits take two periods: the last row's time is 2 T
    T = 2 * np.pi / DEFAULT.replace(e=0.01).mission().orbital_rate
    assert float(rows[-1]["time_min"]) == pytest.approx(2 * T / 60, rel=1e-12)


def test_strobe_bifurcation_map_steady_parse(capsys):
    assert main(["strobe", "--orbits", "3", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 4
    assert main(["bifurcation", "--n-e", "3", "--orbits", "4", "--model", "note"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 3 * 5
    m = DEFAULT.mission()  # (drag on by default, as in the dashboard)
    b = tm.bifurcation(m.params(), np.linspace(0, 0.02, 3), 4, drag=m, model="note")
    assert float(rows[-1]["alpha2_deg"]) == pytest.approx(np.degrees(b.states[-1, -1, 1]),
                                                          rel=1e-15)
    assert main(["map", "--n", "3", "--orbits", "5", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)) == 9
    assert main(["steady", "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st[1]["model"] == "tidal"
    assert st[1]["alpha2_deg"] == pytest.approx(np.degrees(tm.steady_pitch(m, "tidal").alpha2))


@pytest.mark.parametrize("args, words", [
    (["modes", "--eps-L", "-1"], "--eps-L must be"),  # (the option's name, issue 30)
    (["simulate", "-e", "1.5"], "-e must be"),
    (["strobe", "--orbits", "0"], "--orbits must be"),
    (["simulate", "--model", "warp"], "invalid choice"),
    (["nope"], "invalid choice"),
    (["simulate", "--orbits", "x"], "invalid float"),
    (["steady", "--probe-altitude", "50"], "--probe-altitude [km] must be in [90.0, 1900.0]"),
    (["figure", "fig9", "--out", "x"], "figure must be one of"),
])
def test_bad_options_one_line_exit_2(args, words):
    code, out, err = run(*args)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tethermodel: error:") and words in lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("args, counts", [
    (["bifurcation", "--n-e", "300", "--orbits", "4"], "300/300 cases"),
    (["map", "--n", "20", "--orbits", "4"], "400/400 cases"),
    (["strobe", "--orbits", "3"], "3/3 orbits"),
    (["simulate", "--orbits", "2"], "2/2 orbits"),
])
@pytest.mark.slow
def test_progress_bar_counts_the_work(args, counts):
    """With --progress the bar is drawn on stderr (not a terminal here) and ends at the
    full count; without it, stderr stays empty. Neither depends on the machine's speed."""
    code, out, err = run(*args, "--progress", "--json")
    assert code == 0 and out
    assert f"{args[0]}: 100%" in err and counts in err
    code, _, err = run(*args, "--json")
    assert code == 0 and err == ""


def test_chunked_batches_equal_one_batch(capsys):
    """The CLI runs a bifurcation in chunks (for its bar): the same bits as one API call."""
    assert main(["bifurcation", "--n-e", "300", "--orbits", "3", "--json", "--no-drag"]) == 0
    rows = json.loads(capsys.readouterr().out)
    b = tm.bifurcation(DEFAULT.params(), np.linspace(0, 0.02, 300), 3, model=DEFAULT.model)
    np.testing.assert_allclose([r["alpha2_deg"] for r in rows],
                               np.degrees(b.states[:, :, 1].ravel()), rtol=1e-15)


@pytest.mark.parametrize("args, words", [
    (["simulate", "-e", "0.999", "--orbits", "1"], "not making progress"),
    (["simulate", "--drag", "--probe-altitude", "90", "-H", "3"], "lower probe at 90 km"),
    (["bifurcation", "--n-e", "100000000"], "n_e must be in [1, 100000]"),
    (["map", "--n", "100000"], "n * n must be in [1, 100000]"),
    (["bifurcation", "--n-e", "100000", "--orbits", "1000"], "GiB of outputs"),
    (["simulate", "--orbits", "2000", "--points-per-orbit", "10000"], "output points"),
    (["simulate", "--orbits", "20000"], "--orbits must be in (0.0, 2739]"),
])
@pytest.mark.slow
def test_work_that_cannot_finish_is_refused_or_stopped(args, words):
    """Near-parabolic orbits and a probe at 90 km in 3 km air stall the integrator: it
    stops (an evaluation budget per orbit, so within seconds, not a wall-clock limit);
    grids too large for memory or time are refused before any work, with the estimate."""
    code, out, err = run(*args)
    assert code == 2 and out == "" and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and words in err


@pytest.mark.slow
def test_output_path_problems_are_one_line_and_leave_nothing(tmp_path):
    (tmp_path / "file.txt").write_text("keep")
    cases = [(["simulate", "--orbits", "1", "--out", str(tmp_path / "no" / "x.csv")],
              "does not exist"),
             (["simulate", "--orbits", "1", "--out", str(tmp_path)], "is a folder"),
             (["report", "--out", str(tmp_path / "file.txt")], "is a file"),
             (["figure", "modes", "--out", str(tmp_path / "no" / "f")], "does not exist")]
    for args, words in cases:
        code, out, err = run(*args)
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]
    assert (tmp_path / "file.txt").read_text() == "keep"


def test_a_failed_write_leaves_no_partial_file(tmp_path):
    """The file appears whole or not at all: a failure while writing removes the
    temporary file and leaves an existing target as it was."""
    from tethermodel.files import atomic

    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert target.read_text() == "old" and sorted(tmp_path.iterdir()) == [target]
    with atomic(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new" and sorted(tmp_path.iterdir()) == [target]


def test_a_written_file_has_a_new_files_permissions(tmp_path):
    """An output file is readable as any new file is (0666 less the umask: 0644 under
    umask 022), not private like a temporary file (0600)."""
    import os
    import stat

    from tethermodel.files import atomic

    before = os.umask(0o022)
    try:
        with atomic(tmp_path / "out.csv") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(before)
    assert stat.S_IMODE((tmp_path / "out.csv").stat().st_mode) == 0o644


@pytest.mark.browser
@pytest.mark.slow
@pytest.mark.parametrize("name, text", [("fig1", "α₁ at perigee [deg]"), ("fig2", "max |α₂| [deg]"),
                                        ("modes", "ω/n [-]"), ("history", "α₂ [deg]"),
                                        ("lumped", "β, out of plane [deg]")])
def test_figure_files(tmp_path, name, text):
    """Typeset axis labels with units (issue 19 item 4), PNG at twice the pixels without the
    toolbar and SVG (item 6)."""
    code, out, err = run("figure", name, "--out", str(tmp_path / name), "--json",
                         "--orbits", "2", "--resolution", "coarse")
    assert code == 0, err
    files = json.loads(out)[0]
    html = Path(files["html"]).read_text()
    assert "Bokeh" in html and json.dumps(text)[1:-1] in html  # (as the page's JSON has it)
    png = Path(files["png"]).read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    from PIL import Image

    with Image.open(files["png"]) as im:
        im.load()
        assert im.size[0] > 500 and im.getextrema() != ((255, 255),) * len(im.getbands())
        png_size = im.size
    svg = Path(files["svg"]).read_text()
    assert svg.lstrip().startswith("<svg") and "<path" in svg
    # the PNG at print resolution: twice the pixels of the same layout drawn at scale 1
    from app.inputs import DEFAULT
    from app.report import PNG_SCALE, figure, layout

    drawn = layout(figure(name, DEFAULT.replace(orbits=2), 0), toolbar=False)
    from bokeh.models import Plot

    assert all(p.toolbar_location is None for p in drawn.select({"type": Plot}))
    assert getattr(drawn, "toolbar_location", None) is None
    assert PNG_SCALE == 2 and png_size[0] >= 2 * 600


@pytest.mark.browser
@pytest.mark.slow
def test_a_png_has_the_requested_scale_and_no_toolbar(tmp_path):
    """`figure --scale 3` draws the same figure as `--scale 2` with 3/2 the pixels each way
    (the toolbar, which would not scale so, is not drawn)."""
    from PIL import Image

    sizes = []
    for scale in (2, 3):
        code, out, err = run("figure", "modes", "--out", str(tmp_path / f"m{scale}"), "--json",
                             "--scale", str(scale))
        assert code == 0, err
        with Image.open(json.loads(out)[0]["png"]) as im:
            sizes.append(im.size)
    (w2, h2), (w3, h3) = sizes
    assert 2 * w3 == 3 * w2 and 2 * h3 == 3 * h2


@pytest.mark.slow
def test_claims_match_api(capsys):
    assert main(["claims", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows[0]["note_model"] == tm.modes(tm.Mission().params(), "note").ratio[0]
    assert rows[2]["note_model"] == tm.resonance_eps_L(1.0)


REPORT_SECTIONS = ("Provenance", "Parameters", "Mission in SI", "Assumptions", "Time histories",
                   "Tensions", "Eigen-analysis", "Fig. 1 (note model)", "Fig. 1 (tidal model)",
                   "Fig. 2 (note model)", "Fig. 2 (tidal model)", "Steady drag pitch",
                   "Feasibility", "Uncertainty", "Beyond the Note", "Design selection",
                   "Where the Note", "Errata of the printed Note")
REPORT_FIGURES = 9  # histories, tensions, modes, Fig. 1 x 2, Fig. 2 x 2, lumped, design


def _pdf_outline(pdf: bytes) -> list[str]:
    """The titles of a PDF's outline (bookmarks): literal or UTF-16 hex strings."""
    def text(t: bytes) -> str:
        if t.startswith(b"<"):
            raw = bytes.fromhex(t[1:-1].decode())
            return raw[2:].decode("utf-16-be") if raw[:2] == b"\xfe\xff" else raw.decode()
        return re.sub(rb"\\(.)", rb"\1", t[1:-1]).decode("latin-1")
    return [text(t) for t in re.findall(rb"/Title\s*(\((?:[^()\\]|\\.)*\)|<[0-9A-Fa-f]+>)",
                                        pdf)]


@pytest.mark.browser
@pytest.mark.slow
def test_report_has_every_section_in_html_and_pdf(tmp_path):
    """Issue 19 item 6: the report as HTML (interactive) and as a static PDF printed by
    chromium: every section (the PDF's outline names them), the figures as images, and the
    provenance (commit, date, each figure's grid)."""
    code, out, err = run("report", "--out", str(tmp_path / "rep"), "--resolution", "coarse",
                         "--json")
    assert code == 0, err
    files = json.loads(out)[0]
    html = Path(files["report"]).read_text()
    for section in REPORT_SECTIONS:
        assert section in html, section
    assert "<script src=\"http" not in html  # self-contained: inline resources
    assert "commit " in html and "17 e in [0, 0.02] x 20 perigees" in html
    assert "4 x 4 grid" in html  # (the coarse stage's, as asked)
    pdf = Path(files["pdf"]).read_bytes()
    assert pdf[:5] == b"%PDF-"
    outline = _pdf_outline(pdf)
    for section in REPORT_SECTIONS:
        assert any(t.startswith(section) for t in outline), section
    # each figure an image (a PNG embedded in the printed page)
    assert len(re.findall(rb"/Subtype\s*/Image", pdf)) >= REPORT_FIGURES
    assert sorted(p.name for p in (tmp_path / "rep").iterdir()) == ["report.html", "report.pdf"]


def test_json_output_is_strict_json(capsys):
    """NaN is not JSON: a tumbled case's NaN peaks are written as null, and the output
    parses with NaN refused."""
    def refuse(name):
        raise ValueError(f"bare {name} in the output")

    assert main(["map", "--n", "3", "--orbits", "30", "-e", "0.1", "--eps-m", "0.5",
                 "--json"]) == 0
    rows = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert len(rows) == 9
    from tethermodel.cli import json_value

    assert json_value([float("nan"), np.float64(1.5), np.bool_(True), {"a": np.inf}]) == [
        None, 1.5, True, {"a": None}]


@pytest.mark.slow
def test_headless_commands_run_on_the_base_install():
    """The headless commands run with only what ``pip install .`` installs: every import of
    a distribution outside the closure of tethermodel's own requirements (no extras: not
    Panel, HoloViews, Bokeh, Dask, Zarr, Selenium) fails, as it would on such a machine."""
    script = """
import contextlib, importlib.abc, importlib.metadata as md, io, re, sys
def closure(name, seen):
    key = re.sub(r"[-_.]+", "-", name).lower()
    if key in seen:
        return
    seen.add(key)
    for req in md.requires(name) or ():
        if "extra ==" not in req:
            dep = re.match(r"[A-Za-z0-9._-]+", req).group()
            with contextlib.suppress(md.PackageNotFoundError):
                closure(dep, seen)
base = set()
closure("tethermodel", base)
owners = md.packages_distributions()
refused = {mod for mod, dists in owners.items()
           if not {re.sub(r"[-_.]+", "-", d).lower() for d in dists} & base}
assert {"panel", "bokeh", "dask", "zarr"} <= refused, refused
class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in refused:
            raise ModuleNotFoundError(f"No module named {name!r} (not in the base install)")
sys.meta_path.insert(0, Refuse())
from app.cli import main
for cmd in (["modes"], ["simulate", "--orbits", "1"], ["strobe", "--orbits", "1"],
            ["bifurcation", "--n-e", "2", "--orbits", "2"], ["map", "--n", "2", "--orbits", "2"],
            ["steady"], ["budget"], ["sensitivity"], ["claims"]):
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(cmd) == 0, cmd
for cmd, extra in ((["study", "--grid", "eps_m=0.5", "--orbits", "1"], "studies"),
                   (["figure", "fig1", "--out", "x.png"], "dashboard")):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(cmd) == 2, cmd
    assert err.getvalue().count("\\n") == 1 and f"tethermodel[{extra}]" in err.getvalue()
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                       timeout=600, cwd=Path(__file__).resolve().parents[1])
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"


def test_a_reader_that_leaves_ends_the_command_quietly():
    """`tethermodel simulate | head -1`: the reader closes the pipe long before the output
    ends (300 kB, beyond any pipe's buffer); the command stops with exit 1 and says
    nothing (a broken pipe is an OSError, not an output path's problem)."""
    proc = subprocess.Popen([EXE, "simulate", "--orbits", "20"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().startswith("time_min,")
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=600) == 1
    assert err == ""


def test_budget_command_in_si_with_units(capsys):
    """`tethermodel budget` gives the API's numbers under headers with units; a floor
    above the probe is refused in the unit the user gave."""
    assert main(["budget", "--json", "--isp", "220"]) == 0
    row = json.loads(capsys.readouterr().out)[0]
    b = tm.drag_budget(DEFAULT.mission(), isp=220.0)
    assert row["force_N"] == b.force and row["propellant_per_day_kg"] == b.propellant_per_day
    assert row["decay_per_day_km"] == b.decay_per_day
    code, _, err = run("budget", "--floor-altitude", "200")
    assert code == 2 and "--floor-altitude [km] must be in [90.0, 130.0]" in err


def test_feasibility_command_in_si(capsys):
    """`tethermodel feasibility` prints the API's sweep with units in every header and the
    lowest passing altitude with its criterion; a sweep below 90 km is refused in km."""
    assert main(["feasibility", "--top", "130", "--bottom", "110", "--step", "10",
                 "--orbits", "5", "--json"]) == 0
    out, err = capsys.readouterr()
    rows = json.loads(out)
    f = tm.feasibility(DEFAULT.mission(), orbits=5, top=130e3, bottom=110e3, step=10e3)
    assert [r["peak2_deg"] for r in rows] == [r.peak2 for r in f.rows]
    assert all(k.endswith(("_deg", "_km", "_N")) or k in ("passed", "reason") for k in rows[0])
    assert f"lowest passing altitude {f.lowest:g} km" in err and "20 deg" in err
    code, _, err = run("feasibility", "--bottom", "80")
    assert code == 2 and "--bottom [km] must be in [90.0, 2000.0]" in err


@pytest.mark.parametrize("args, opt", [
    (["modes", "--drag"], "--drag"), (["modes", "--model", "tidal"], "--model"),
    (["modes", "-H", "8"], "-H"), (["steady", "-e", "0.01"], "-e"),
    (["steady", "-e0.01"], "-e"), (["claims", "--no-drag"], "--no-drag"),
    (["budget", "-e=0.01"], "-e"), (["feasibility", "--drag"], "--drag"),
    (["budget", "--model", "note-linear"], "--model note-linear"),
])
def test_an_option_a_command_would_ignore_is_refused(args, opt):
    """modes prints every model at e = 0 without drag, steady every model on a circular
    orbit: an option they would ignore is one line and exit 2, not silently dropped."""
    code, out, err = run(*args)
    assert code == 2 and out == ""
    why = REFUSALS[args[0]][1] if opt in REFUSALS[args[0]][0] else (
        "it needs one of note, tidal, exact")
    assert err.strip() == f"tethermodel: error: {opt} does not apply to '{args[0]}': {why}"


@pytest.mark.parametrize("cmd", sorted(REFUSALS))
def test_a_command_offers_only_the_options_it_reads(cmd, capsys):
    """A command's parser has only its own options (issue 28 item 5): its --help lists
    none that it would ignore, nor the lumped model's outside simulate and study, and lists
    the shared ones it reads."""
    from app.cli import VIEW_COMMANDS
    from tethermodel.cli import LUMPED_COMMANDS, LUMPED_OPTIONS

    with pytest.raises(SystemExit) as done:
        main([cmd, "--help"])
    assert done.value.code == 0
    words = set(capsys.readouterr().out.replace(",", " ").replace("]", " ").split())
    ignored = set(REFUSALS[cmd][0]) | (  # (the views draw the lumped tether too)
        set() if cmd in (*LUMPED_COMMANDS, *VIEW_COMMANDS) else set(LUMPED_OPTIONS))
    assert not ignored & words
    assert "--json" in words and ("--eps-m" in words or "--eps-m" in ignored)


@pytest.mark.parametrize("cmd", ["figure fig1", "report"])
def test_every_review_input_reaches_figure_and_report(cmd):
    """Issue 28 item 1: every field of app.inputs.Inputs can be set for the figures and the
    report (a review of a non-default tether, say), each by the option of its name in its
    own unit; a value outside its control's range in the dashboard is refused by name."""
    import dataclasses

    from app.cli import _inputs, parser
    from app.inputs import DEFAULT, DESIGN_AXES, Inputs

    new = {"models": ("exact", "tidal", "note"), "drag": False, "atmosphere": "ussa1976",
           "overlays": ("eq5", "eq12"), "design_axes": DESIGN_AXES[1], "rotating_air": True}
    argv = [*cmd.split(), "--out", "x", "--model", "exact", "--no-drag", "--rotating-air",
            "--atmosphere", "ussa1976", "--overlays", "eq5,eq12", "--design-axes",
            DESIGN_AXES[1]]
    for f in dataclasses.fields(Inputs):
        if f.name not in new:  # a number: a little above its default, inside every range
            value = type(f.default)(f.default + 1) if isinstance(f.default, int) else \
                f.default + 0.01
            new[f.name] = value
            argv += [{"e": "-e", "H": "-H"}.get(f.name, f"--{f.name.replace('_', '-')}"),
                     str(value)]
    assert _inputs(parser().parse_args(argv)) == DEFAULT.replace(**new)
    code, _, err = run(*cmd.split(), "--out", "x", "--beads", "0")
    assert code == 2 and "--beads must be in [2, 30]" in err


def test_the_report_states_every_review_input():
    """Issue 28 item 1: the report's parameters table lists every field of the inputs, from
    its declaration (group, words, unit), with the value the review was drawn with: a
    non-default tether and requirement show in it."""
    from app.inputs import CONTROLS, DEFAULT, FIELDS, GROUPED
    from app.report import parameters_table

    shown = DEFAULT.replace(tether_density=1440.0, max_pitch=12.5, rotating_air=True,
                            models=("exact", "note"))
    rows = {r.split(" | ")[1]: r.split(" | ") for r in parameters_table(shown).splitlines()[2:]}
    assert list(rows) == [n for names in GROUPED.values() for n in names]
    assert set(rows) == set(FIELDS)
    for name, expect in (("tether_density", "1440"), ("max_pitch", "12.5"),
                         ("rotating_air", "on"), ("models", "exact, note"), ("eps_m", "0.5")):
        assert rows[name][3] == expect, name
        assert rows[name][4].rstrip(" |") == (CONTROLS[name]["unit"] or "-")


def _m(*args) -> tm.Mission:
    """The Mission the command line builds for ``steady`` and these options."""
    from tethermodel.cli import _mission, parser

    return _mission(parser().parse_args(["steady", *args]))


def test_mission_options_reach_the_mission_in_si():
    m = _m("--m1", "300", "--tether-length", "120", "--tether-diameter", "2", "--cd-tether",
           "2.0", "--cd-probe", "1.8", "--area1", "0.7", "--probe-altitude", "125")
    assert (m.m1, m.length, m.tether_diameter, m.cd_tether, m.cd_probe, m.area1) == (
        300.0, 120e3, 2e-3, 2.0, 1.8, 0.7)
    assert m.perigee_altitude == 125e3 + 120e3  # the lower probe stays where it was asked
    w = _m("--atmosphere", "nrlmsis", "--f107", "250", "--f107a", "200", "--ap", "30",
           "--date", "2024-05-11T00:00").atmosphere
    assert (w.f107, w.f107a, w.ap, w.date) == (250.0, 200.0, 30.0, "2024-05-11T00:00")
    assert _m() == DEFAULT.mission()  # no option: the dashboard's mission


def _budget(*args) -> dict:
    code, out, err = run("budget", "--json", *args)
    assert code == 0, err
    return json.loads(out)[0]


@pytest.mark.slow
def test_the_budget_follows_the_mission_options():
    """Delta-v is force / orbiter mass (exactly twice for half the mass); the tether's drag
    is proportional to its diameter and the probes' to their area: twice, less the density
    drop where the steadier tilt lifts the tether (L1 (1 - cos alpha) is about 0.3 km more
    at 5 deg than at 2.5 deg: a few % at H = 10 km)."""
    base = _budget()
    half = _budget("--orbiter-mass", "45000")
    assert half["delta_v_per_day_m_per_s"] == pytest.approx(2 * base["delta_v_per_day_m_per_s"],
                                                            rel=1e-12)
    thick = _budget("--tether-diameter", "2")
    assert 1.9 < thick["force_tether_N"] / base["force_tether_N"] < 2
    big = _budget("--area1", "1.0")
    assert 1.9 < big["force_probes_N"] / base["force_probes_N"] < 2


def test_a_stronger_sun_tilts_the_tether_more():
    """F10.7 heats and lifts the thermosphere: at 130 km the density, and with it the steady
    pitch, grows with solar activity (NRLMSIS 2.1; by about 20% from F10.7 = 70 to 250 at
    this altitude, more higher up)."""
    def alpha1(f107):
        code, out, err = run("steady", "--json", "--atmosphere", "nrlmsis", "--f107", f107,
                             "--f107a", f107)
        assert code == 0, err
        return next(r for r in json.loads(out) if r["model"] == "tidal")["alpha1_deg"]

    low, mid, high = alpha1("70"), alpha1("150"), alpha1("250")
    assert low < mid < high and high > 1.1 * low


def test_a_run_started_steady_on_a_circular_orbit_stays_there(capsys):
    """--start steady releases the probes at the drag equilibrium: on a circular orbit
    they stay at it (to the integrator's accuracy), the initial rates as given."""
    assert main(["simulate", "--start", "steady", "-e", "0", "--orbits", "1",
                 "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    s = tm.steady_pitch(DEFAULT.replace(e=0.0).mission(), DEFAULT.model)
    for r in rows:
        assert abs(r["alpha1_deg"] - s.alpha1 * 180 / np.pi) < 1e-6
        assert abs(r["alpha2_deg"] - s.alpha2 * 180 / np.pi) < 1e-6
    assert main(["simulate", "--orbits", "0.1", "--dalpha1-0", "5.7", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)[0]
    assert first["dalpha1_dtheta"] == pytest.approx(5.7 / (180 / np.pi), rel=1e-15)


@pytest.mark.parametrize("args, message", [
    (["steady", "--f107", "250"], "--f107 applies to --atmosphere nrlmsis only"),
    (["simulate", "--no-drag", "--cd-tether", "1"], "--cd-tether does not apply with --no-drag"),
    (["simulate", "--orbiter-mass", "1e4"], "--orbiter-mass does not apply to 'simulate'"),
    (["report", "--m1", "300", "--out", "x"], "--m1 does not apply to 'report'"),
    (["modes", "--tether-diameter", "2"], "--tether-diameter does not apply to 'modes'"),
    (["simulate", "--start", "steady", "--no-drag"], "--start steady needs drag"),
    (["steady", "--tether-diameter", "-1"], "--tether-diameter -1 mm is out of range"),
    (["steady", "--atmosphere", "nrlmsis", "--date", "soon"], "--date 'soon'"),
])
def test_a_mission_option_that_cannot_apply_is_refused(args, message):
    code, out, err = run(*args)
    assert code == 2 and out == "" and message in err and "Traceback" not in err


def test_uncertainty_and_sensitivity_commands_equal_the_api(capsys):
    from tethermodel.uncertainty import METRICS

    assert main(["uncertainty", "--samples", "5", "--seed", "3", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    mc = tm.monte_carlo(DEFAULT.mission(), samples=5, seed=3)
    assert [r["quantity"] for r in rows] == [w for _, w in METRICS.values()]
    assert [r["p50"] for r in rows] == [mc.envelope(k)[1] for k in METRICS]
    assert main(["sensitivity", "--json"]) == 0
    rows = {r["with_respect_to"]: r for r in json.loads(capsys.readouterr().out)}
    s = tm.sensitivities(DEFAULT.mission())
    assert rows["density"]["dalpha1_dln_deg"] == s.density[0]
    assert rows["scale_height"]["dalpha2_dln_deg"] == s.scale_height[1]


def test_study_command_equals_the_api_in_cli_units(capsys, tmp_path):
    """--grid values are in the units a person reads (km here) and the CSV's columns name
    them; with --out the study goes to a Zarr store that a second run resumes untouched."""
    assert main(["study", "--grid", "eps_m=0.3,0.6", "--grid", "probe_altitude=130:140:2",
                 "--orbits", "8", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    ds = tm.study({"eps_m": [0.3, 0.6], "probe_altitude": [130e3, 140e3]}, 8,
                  mission=DEFAULT.mission())
    assert [r["probe_altitude_km"] for r in rows] == [130.0, 140.0, 130.0, 140.0]
    assert [r["peak1_deg"] for r in rows] == list(ds.peak1.values.ravel())
    store = tmp_path / "s.zarr"
    for _ in range(2):
        assert main(["study", "--grid", "sample=0:3:4", "--orbits", "5", "--out",
                     str(store)]) == 0
    assert (store / "done").exists()
    code, _, err = run("study", "--grid", "e=0:0.1:x")
    assert code == 2 and "--grid e" in err


@pytest.mark.parametrize("argv, words", [
    (["study", "--grid", "eps_m=0.5", "--out", "/proc/x"], "--out"),
    (["design", "--no-verify", "--space", "eps_m=0.5", "--store", "/proc/y"], "--store"),
    (["bifurcation", "--e-max", "1.0"], "--e-max"),
    (["simulate", "-H", "0.5"], "-H [km]"),
    (["steady", "--probe-altitude", "50"], "--probe-altitude [km]"),
    (["simulate", "--eps-m", "1e308"], "--eps-m"),
    (["strobe", "--orbits", "100000"], "--orbits"),
    (["study", "--grid", "sample=0:99999:100000", "--orbits", "300"], "give --out"),
])
def test_edges_fail_in_one_line_naming_the_option_before_any_work(argv, words):
    """Issue 30 item 8: one line, exit 2, the option's own name and unit; nothing computed
    first (no warning lines, no traceback), work beyond its bound refused with the
    estimate."""
    code, out, err = run(*argv)
    assert code == 2 and words in err, err
    assert err.count("\n") == 1 and "Traceback" not in err and not out
