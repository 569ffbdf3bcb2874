"""The design-review report and the headless figures (shared by the CLI and the dashboard)."""

from __future__ import annotations

import base64
import dataclasses
import datetime as dt
import functools
import html
import io
import json
import math
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

import panel as pn

import tethermodel as tm
from tethermodel import engine
from tethermodel.files import atomic, output_dir
from tethermodel.simulate import ATOL, RTOL
from tethermodel.uncertainty import monte_carlo, sensitivities

from . import compute, plots
from .inputs import CONTROLS, DEFAULT, GROUPED, GROUPS, Inputs
from .live import draw
from .plots import Plot

REPORT_SAMPLES = 100  # Monte Carlo runs in the report (about 2.5 s)
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]


@dataclass(frozen=True)
class Figure:
    """A view's plots as a file shows them, ``columns`` to a row: drawn by the dashboard's
    own renderer (:func:`app.live.draw`), so that a file is what the reviewer saw."""

    plots: tuple[Plot, ...]
    columns: int = 1


def figure(name: str, inputs: Inputs = DEFAULT, level: int = compute.FINE) -> Figure:
    """The dashboard's view ``name`` (a key of :data:`app.views.FIGURES`) for ``inputs``:
    the view's own plots, the first titled with the inputs it shows (Fig. 1 and Fig. 2 at
    the resolution of stage ``level``, :data:`app.compute.FINE` unless asked)."""
    from .state import DashboardState
    from .views import FIGURES, at_level

    if name not in FIGURES:
        raise ValueError(f"figure must be one of {', '.join(FIGURES)}, got {name!r}")
    state = DashboardState(**{k: list(v) if isinstance(v, tuple) else v
                              for k, v in dataclasses.asdict(inputs).items()})
    view = FIGURES[name](state=state)
    with at_level(level):
        shown = view.figures()
    return Figure(tuple(shown), view.columns)


FILE_WIDTH = 900  # [px] of a plot that fills the window's width in the dashboard (a file
# has no window)
PNG_SCALE = 2  # print resolution of the exported PNG: twice the figure's pixels (default)


def layout(fig: Figure, toolbar: bool = True, backend: str = "canvas"):
    """``fig`` drawn afresh as one Bokeh grid for a file: each plot as the dashboard draws
    it (:func:`app.live.draw`), a responsive one :data:`FILE_WIDTH` wide, with the toolbar
    or none, on ``backend`` ("canvas" for HTML and PNG, "svg" for SVG)."""
    from bokeh.layouts import gridplot

    drawn = []
    for plot in fig.plots:
        if plot.opts.get("responsive"):
            plot = dataclasses.replace(plot, opts={**plot.opts, "responsive": False,
                                                   "width": FILE_WIDTH})
        f = draw(plot).figure
        f.output_backend = backend
        if not toolbar:
            f.toolbar_location = None
        drawn.append(f)
    return gridplot(drawn, ncols=fig.columns, toolbar_location="right" if toolbar else None)


def save_figure(fig: Figure, out: Path, scale: int = PNG_SCALE) -> tuple[Path, Path, Path]:
    """Write ``fig`` as standalone HTML (interactive), as PNG at ``scale`` times its pixels
    and as SVG, both without the toolbar (Bokeh export through Debian's chromium and
    chromium-driver). Returns (html, png, svg)."""
    from bokeh.embed import file_html
    from bokeh.io import export_png, export_svg
    from bokeh.io.webdriver import create_chromium_webdriver
    from bokeh.resources import INLINE

    out = Path(out)
    html_path, png, svg = (out.with_suffix(s) for s in (".html", ".png", ".svg"))
    # the files appear together or not at all (tethermodel.files.atomic)
    with atomic(html_path) as html_tmp, atomic(png) as png_tmp, atomic(svg) as svg_tmp:
        html_tmp.write_text(file_html(layout(fig), INLINE, "tethermodel figure"),
                            encoding="utf-8")
        # (Bokeh scales a PNG by the browser's device pixel ratio)
        driver = create_chromium_webdriver(
            extra_options=[*CHROMIUM_FLAGS, f"--force-device-scale-factor={scale}"])
        try:
            export_png(layout(fig, toolbar=False), filename=str(png_tmp), scale_factor=scale,
                       webdriver=driver)
            export_svg(layout(fig, toolbar=False, backend="svg"), filename=str(svg_tmp),
                       webdriver=driver)
        finally:
            driver.quit()
    return html_path, png, svg


def parameters_table(inputs: Inputs) -> str:
    """Markdown: every review input (:data:`app.inputs.CONTROLS`, sidebar group by group)
    with its value and unit, so that a report states each choice it was drawn with."""
    t = plots.cell

    def value(v) -> str:
        if isinstance(v, bool):
            return "on" if v else "off"
        return ", ".join(v) if isinstance(v, tuple) else f"{v:g}" if isinstance(v, float) \
            else str(v)

    rows = [f"| {t(GROUPS[g] or 'Main sliders')} | {n} | {t(CONTROLS[n]['help'])} | "
            f"{t(value(getattr(inputs, n)))} | {CONTROLS[n]['unit'] or '-'} |"
            for g, names in GROUPED.items() for n in names]
    return ("| group | input | meaning | value | unit |\n|---|---|---|---|---|\n"
            + "\n".join(rows))


def _claims_table(rows) -> str:
    def f(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"

    t = plots.cell
    return ("| claim of the Note | the Note states | Note's model | consistent | exact gravity "
            "| lumped tether | unit | verdict |\n|---|---|---|---|---|---|---|---|\n"
            + "\n".join(f"| {t(r['claim'])} | {t(r['stated'])} | {f(r['note_model'])} | "
                        f"{f(r['consistent'])} | {f(r['exact_gravity'])} | {f(r['lumped'])} | "
                        f"{t(r['unit'])} | {t(r['verdict'])} |" for r in rows))


ERRATA = Path(__file__).resolve().parents[1] / "docs" / "model.md"  # its Sec. 7


def errata_text() -> str:
    """The errata table of the printed Note (docs/model.md Sec. 7) as Markdown."""
    try:
        text = ERRATA.read_text(encoding="utf-8")
    except OSError:
        return "The errata table (docs/model.md Sec. 7) is not installed with this server.\n"
    start = text.find("## 7.")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None].strip() + "\n"


def commit() -> str:
    """The git commit of this checkout, or why there is none (an installed copy)."""
    root = Path(__file__).resolve().parents[1]
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"
    return out + (" with uncommitted changes" if dirty else "")


# what the rigid models assume (docs/model.md, docs/drag.md); the lumped tether releases the
# first four (docs/lumped.md)
ASSUMPTIONS = (
    "The orbiter follows its Kepler orbit: the probes' mass does not move it.",
    "Each tether link is rigid and massless (the Note's links); the lumped tether's are "
    "massive and elastic.",
    "The motion is in the orbit plane: pitch only, no roll.",
    "The air does not rotate with the Earth.",
    "Drag acts across the tether (cross-flow, C_D of the tether) and on both probes (C_D of "
    "the probes, their areas); the density is the atmosphere chosen, exponential from 130 km "
    "with the scale height H unless USSA 1976 or NRLMSIS 2.1 is chosen.",
    "Gravity: the Note's Eqs. (3)-(4) as printed, the consistent second-order tidal field, "
    "or exact inverse-square gravity on each probe (the models chosen).",
    "Fig. 1 and Fig. 2 start from rest (zero pitch and rate) at perigee, as the Note's do.",
)


def _provenance(inputs: Inputs, level: int) -> str:
    """Markdown: commit, date, version, and the orbits, grid and tolerances behind each
    figure of the report."""
    n_e, most, chaos = compute.BIFURCATION_LEVELS[level]
    perigees = inputs.strobe_orbits if most is None else min(inputs.strobe_orbits, most)
    n = compute.MAP_LEVELS[level]
    design = min(level, DESIGN_LEVEL)
    rows = [
        ("time histories", f"{inputs.orbits} orbits from alpha1(0) = {inputs.alpha1_0:g}, "
         f"alpha2(0) = {inputs.alpha2_0:g} deg", "numba engine, fixed steps of "
         f"{engine.STEP_PHASE:g} rad of the fastest mode (DOP853 tableau)"),
        ("tensions", f"{inputs.orbits} orbits", f"scipy DOP853, rtol {RTOL:g}, atol {ATOL:g}"),
        ("Fig. 1", f"{n_e} e in [0, {compute.e_max(inputs.e):g}] x {perigees} perigees from "
         f"rest{', chaos flagged by shadow trajectories' if chaos else ''}",
         f"numba engine, steps of {engine.STEP_PHASE:g} rad of the fastest mode"),
        ("Fig. 2", f"{n} x {n} grid of (eps_m, eps_L), max over {compute.MAP_ORBITS} orbits "
         "from rest", f"numba engine, steps of {engine.STEP_PHASE:g} rad of the fastest mode"),
        ("Design selection", " x ".join(str(n) for n in compute.DESIGN_LEVELS[design][:3])
         + f" designs of (eps_m, eps_L, lower probe altitude), 3 e up to {inputs.e_max:g}, "
         f"{compute.DESIGN_ORBITS} orbits from the drag equilibrium, boundary bisected "
         f"{compute.DESIGN_LEVELS[design][3]} times", "numba engine; the recommended design "
         "re-run by scipy DOP853 and the lumped tether"),
        ("lumped tether", f"{inputs.orbits} orbits, {inputs.beads} beads per link",
         f"trapezoidal rule, {tm.lumped.STEPS_PER_ORBIT} steps per orbit, Newton to "
         f"{tm.lumped.NEWTON_TOL:g} L1"),
    ]
    return (f"tethermodel {version('tethermodel')}, commit {commit()}, made "
            f"{dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}.\n\n"
            "| figure | orbits and grid | integration |\n|---|---|---|\n"
            + "\n".join(f"| {plots.cell(a)} | {plots.cell(b)} | {plots.cell(c)} |"
                        for a, b, c in rows))


def tensions_figure(inputs: Inputs) -> Figure:
    """Both links' top tensions [N] over the history's orbits for each chosen model (scipy's
    DOP853 at tethermodel.simulate's tolerances)."""
    m = inputs.mission()
    y0 = (inputs.alpha1_0 / compute.DEG, inputs.alpha2_0 / compute.DEG, 0.0, 0.0)
    runs = {model: tm.simulate(m.params(), inputs.orbits, model=model, y0=y0,
                               drag=m.drag() if inputs.drag else None, points_per_orbit=100)
            for model in inputs.models}
    shown = []
    for j in (1, 2):
        curves = {model: ((r.tension1 if j == 1 else r.tension2) * m.tension_unit,
                          plots.COLORS[model]) for model, r in runs.items()}
        r = runs[inputs.model]  # (every run on the same grid of true anomaly)
        shown.append(plots.series(r.theta / (2 * math.pi), curves, plots.ORBITS,
                                  (f"T{j}", f"T{j} (top of link {j}) [N]"),
                                  f"tension of link {j}: " + plots.caption(
                                      inputs, f"{inputs.orbits} orbits",
                                      f"{'with' if inputs.drag else 'no'} drag")))
    return Figure(tuple(shown))


def sections(inputs: Inputs = DEFAULT, level: int = compute.FINE) -> list:
    """The review report as (heading, Markdown, figure or None) sections: provenance,
    parameters, the mission in SI, assumptions, time histories, tensions, eigen-analysis,
    Fig. 1 and Fig. 2 for the consistent and the Note's model, steady drag pitch and budget,
    feasibility, uncertainty, the lumped-mass tether, the claims and the errata. Figures at
    the resolution of stage ``level``."""
    m = inputs.mission()
    p = m.params()
    card = compute.mission_card(inputs, full=True)
    out = [
        ("Provenance", _provenance(inputs, level), None),
        ("Parameters", parameters_table(inputs), None),
        ("Mission in SI", plots.mission_card(card) + "\n\n"
         "| m1 [kg] | m2 [kg] | M [kg] | L1 [km] | L2 [km] | p [km] | lam | "
         "A1 [m^2] | d [mm] | C_D tether / probes |\n|---|---|---|---|---|---|---|---|---|---|\n"
         f"| {m.m1:g} | {m.m1 * m.eps_m:g} | {m.M:g} | {m.L1 / 1e3:.2f} | {m.L2 / 1e3:.2f} | "
         f"{m.p / 1e3:.1f} | {p.lam:.5f} | {m.area1:g} | {m.tether_diameter * 1e3:g} | "
         f"{m.cd_tether:g} / {m.cd_probe:g} |", None),
        ("Assumptions", "\n".join(f"- {a}" for a in ASSUMPTIONS), None),
        ("Time histories", f"The chosen models ({', '.join(inputs.models)}) and overlays.",
         figure("history", inputs, level)),
        ("Tensions", "Top tensions of both links [N] over the same orbits.",
         tensions_figure(inputs)),
        ("Eigen-analysis (e = 0)", plots.modes_table(compute.modes_rows(inputs)),
         figure("modes", inputs, level)),
    ]
    both = [inputs.replace(models=(model,)) for model in ("tidal", "note")]
    for shown in both:
        out.append((f"Fig. 1 ({shown.model} model): perigee samples vs e", "",
                    figure("fig1", shown, level)))
    for shown in both:
        out.append((f"Fig. 2 ({shown.model} model): max |alpha1|, |alpha2| over (eps_m, "
                    "eps_L), without and with drag", "", figure("fig2", shown, level)))
    out += [
        ("Steady drag pitch and the orbiter's drag budget",
         plots.drag_table(compute.drag_summary(inputs)), None),
        ("Feasibility", plots.feasibility_table(compute.feasibility(inputs)) + "\n\n"
         + compute.feasibility_verdict(inputs), None),
        ("Uncertainty", plots.uncertainty_table(
            sensitivities(m, inputs.model), monte_carlo(m, inputs.model,
                                                        samples=REPORT_SAMPLES)), None),
        ("Beyond the Note: a lumped-mass tether",
         "The tether with its mass, elasticity and slack, in 3-D, drag on every element "
         "(docs/lumped.md); the claims table below sets its numbers beside the rigid "
         "models'.\n\n" + plots.lumped_table(compute.lumped(inputs), m,
                                              compute.lumped_modes(inputs)[0],
                                              compute.lumped_steady(inputs),
                                              compute.lumped_resolution(inputs)),
         figure("lumped", inputs, level)),
        ("Design selection", _design_text(inputs, min(level, DESIGN_LEVEL)),
         figure("design", inputs, min(level, DESIGN_LEVEL))),
        ("Where the Note's claims hold", _claims_table(tm.claims(m)), None),
        ("Errata of the printed Note", errata_text().split("\n", 1)[1], None),
    ]
    return out


# the Design tab's stage the report shows: its finest costs 10-20 s more than the medium one,
# beside the 35 s of the recommended design's checks (the report's budget)
DESIGN_LEVEL = compute.MEDIUM


def _design_text(inputs: Inputs, level: int) -> str:
    """Markdown: the Design tab's search for the inputs' requirements, the recommended
    design and how each requirement holds by the engine, the scipy reference and the
    lumped tether (with its resolution)."""
    ds = compute.design(inputs, level=level, verify=True)
    return ("Designs over the Design tab's space (docs/design.md): each evaluated from its "
            "drag equilibrium, the region's boundary located, the recommended design the one "
            "with the largest least margin, re-run alone, by the scipy reference and by the "
            "lumped tether.\n\n" + plots.design_table(
                json.loads(ds.attrs["recommended"]), json.loads(ds.attrs["requirements"]),
                int(ds.feasible.sum()), int(ds.feasible.size),
                json.loads(ds.attrs["verification"])))


TITLE = "Design review: dual-probe tether"


def report(inputs: Inputs = DEFAULT, level: int = compute.FINE, secs=None) -> pn.Column:
    """The review report as a Panel layout of :func:`sections` (``secs`` if given; figures
    interactive)."""
    items = [pn.pane.Markdown(f"# {TITLE}", sizing_mode="stretch_width")]
    for heading, text, fig in secs or sections(inputs, level):
        items.append(pn.pane.Markdown(f"## {heading}\n\n{text}", sizing_mode="stretch_width"))
        if fig is not None:
            items.append(pn.pane.Bokeh(layout(fig)))
    return pn.Column(*items, width=1000)


PRINT_STYLE = """
body { font-family: sans-serif; font-size: 10pt; margin: 0; }
h1 { font-size: 18pt; } h2 { font-size: 13pt; margin-top: 1.2em; break-after: avoid; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 8.5pt; }
th, td { border: 1px solid #999; padding: 2px 5px; text-align: left; }
img { width: 100%; break-inside: avoid; }
@page { size: A4; margin: 14mm; }
"""


def print_html(secs, images: list) -> str:
    """The report as static HTML for printing: each section's Markdown (raw HTML off) and
    its figure as an embedded PNG (``images``: base64 PNG or None per section)."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    body = [f"<h1>{html.escape(TITLE)}</h1>"]
    for (heading, text, _), image in zip(secs, images, strict=True):
        body.append(f"<h2>{html.escape(heading)}</h2>")
        if text:
            body.append(md.render(text))
        if image is not None:
            body.append(f'<img alt="{html.escape(heading)}" src="data:image/png;base64,'
                        f'{image}">')
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>"
            f"{html.escape(TITLE)}</title><style>{PRINT_STYLE}</style></head><body>"
            + "\n".join(body) + "</body></html>")


PDF_TIMEOUT = 300  # [s] for chromium to print the report


def save_pdf(secs, path: Path) -> Path:
    """Print ``secs`` to the PDF ``path`` through Debian's chromium: the figures as PNG at
    PNG_SCALE times their pixels, the headings as the PDF's outline. Written whole or not
    at all."""
    from bokeh.io.export import get_screenshot_as_png
    from bokeh.io.webdriver import create_chromium_webdriver

    driver = create_chromium_webdriver(
        extra_options=[*CHROMIUM_FLAGS, f"--force-device-scale-factor={PNG_SCALE}"])
    images = []
    try:
        for _, _, fig in secs:
            if fig is None:
                images.append(None)
                continue
            png = get_screenshot_as_png(layout(fig, toolbar=False), driver=driver,
                                        scale_factor=PNG_SCALE)
            buf = io.BytesIO()
            png.save(buf, format="PNG")
            images.append(base64.b64encode(buf.getvalue()).decode())
    finally:
        driver.quit()
    with tempfile.TemporaryDirectory() as tmp_dir, atomic(path) as tmp:
        page = Path(tmp_dir) / "report.html"
        page.write_text(print_html(secs, images), encoding="utf-8")
        try:
            subprocess.run([CHROMIUM, "--headless", *CHROMIUM_FLAGS, "--no-pdf-header-footer",
                            "--generate-pdf-document-outline", f"--print-to-pdf={tmp}",
                            page.as_uri()], capture_output=True, timeout=PDF_TIMEOUT,
                           check=True)
        except (OSError, subprocess.SubprocessError) as exc:
            raise RuntimeError(f"chromium could not print the PDF: {type(exc).__name__}"
                               ) from None
        if not tmp.exists() or tmp.read_bytes()[:5] != b"%PDF-":
            raise RuntimeError("chromium wrote no PDF")
    return path


CHROMIUM = "chromium"  # Debian's (scripts/test installs it, and the Dockerfile)


def save_report(out_dir: Path, inputs: Inputs = DEFAULT, level: int = compute.FINE,
                pdf: bool = True) -> list[Path]:
    """Write DIR/report.html, self-contained (inline resources), and DIR/report.pdf (static,
    :func:`save_pdf`) from one computation of the sections. Returns the files."""
    out = output_dir(out_dir)
    secs = sections(inputs, level)
    path = out / "report.html"
    with atomic(path) as tmp:
        report(inputs, level, secs).save(tmp, resources="inline",
                                         title="tethermodel design review")
    return [path, save_pdf(secs, out / "report.pdf")] if pdf else [path]


REPORT_TIMEOUT = 900  # [s] for the dashboard's report (its build measured at 90-130 s)


class Reports:
    """The dashboard's reports: the stage whose resolution their figures have
    (``tether-dashboard --report-resolution``, fine unless asked)."""

    level = compute.FINE


def report_bytes(inputs: Inputs) -> io.BytesIO:
    """The report HTML in memory (the dashboard's download button; the last few are kept,
    so a second click on the same inputs costs nothing)."""
    return io.BytesIO(_report_html(inputs, Reports.level))


@functools.lru_cache(maxsize=4)
def _report_html(inputs: Inputs, level: int) -> bytes:
    """The report's self-contained HTML at stage ``level``, built in a process of its own:
    Panel's save of inline resources switches Panel's resource mode for the whole process
    while it runs, and every other session's page then fetched its stylesheets from Panel's
    CDN (an air-gapped review room reaches no CDN; a browser test holds it)."""
    fields = json.dumps(dataclasses.asdict(inputs))
    try:
        done = subprocess.run([sys.executable, "-m", "app.report", fields, str(int(level))],
                              capture_output=True, timeout=REPORT_TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"the report took longer than {REPORT_TIMEOUT} s") from None
    if done.returncode != 0:
        lines = done.stderr.decode(errors="replace").strip().splitlines()
        raise RuntimeError(lines[-1] if lines else "the report's process failed")
    return done.stdout


def report_html(inputs: Inputs, level: int = compute.FINE) -> bytes:
    """The report's self-contained HTML at stage ``level``, built in this process
    (``python -m app.report``)."""
    buf = io.StringIO()
    report(inputs, level).save(buf, resources="inline", title="tethermodel design review")
    return buf.getvalue().encode()


if __name__ == "__main__":  # the dashboard's report process: inputs as JSON, stage, HTML out
    given = json.loads(sys.argv[1])
    sys.stdout.buffer.write(report_html(Inputs(**{
        k: tuple(v) if isinstance(v, list) else v for k, v in given.items()}),
        int(sys.argv[2])))
