"""The design-review report and the headless figures (shared by the CLI and the dashboard)."""

from __future__ import annotations

import dataclasses
import datetime as dt
import functools
import io
import math
from importlib.metadata import version
from pathlib import Path

import holoviews as hv
import panel as pn

import tethermodel as tm
from tethermodel.uncertainty import monte_carlo, sensitivities

from . import compute, plots
from .files import atomic, output_dir
from .inputs import DEFAULT, Inputs

REPORT_SAMPLES = 100  # Monte Carlo runs in the report (about 2.5 s)
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]


def figure(name: str, inputs: Inputs = DEFAULT):
    """The dashboard's view ``name`` (a key of :data:`app.views.FIGURES`) for ``inputs`` as
    one HoloViews layout: the view's own plots, the first titled with the inputs it shows
    (Fig. 1 and Fig. 2 are of the first chosen model)."""
    from .state import DashboardState
    from .views import FIGURES

    if name not in FIGURES:
        raise ValueError(f"figure must be one of {', '.join(FIGURES)}, got {name!r}")
    state = DashboardState(**{k: list(v) if isinstance(v, tuple) else v
                              for k, v in dataclasses.asdict(inputs).items()})
    view = FIGURES[name](state=state)
    shown = view.figures()
    first = shown[0]
    shown[0] = dataclasses.replace(first, opts={**first.opts, "title": _title(name, inputs,
                                                                          first)})
    return hv.Layout([plot.element() for plot in shown]).cols(view.columns)


def _title(name: str, inputs: Inputs, plot) -> str:
    """An exported figure's title: the view's, with the inputs that the dashboard shows
    beside it (its controls)."""
    drag = "with" if inputs.drag else "no"
    if name == "fig1":
        return (f"Fig. 1, {inputs.model} model, zero initial conditions, "
                f"{inputs.strobe_orbits} perigees, eps_m = {inputs.eps_m:g}, "
                f"eps_L = {inputs.eps_L:g}")
    if name == "fig2":
        tumbled = int(compute.parameter_map(inputs)[3].sum())
        return (f"Fig. 2, {inputs.model} model, e = {inputs.e:g}, {drag} drag, {tumbled} "
                "tumbled cells blank")
    if name == "lumped":
        return (f"lumped tether ({inputs.beads} beads per link, E = {inputs.youngs_modulus:g} "
                f"GPa, {inputs.tether_density:g} kg/m^3) beside {', '.join(inputs.models)}: "
                f"eps_m = {inputs.eps_m:g}, eps_L = {inputs.eps_L:g}, e = {inputs.e:g}, "
                f"{drag} drag")
    if name == "history":
        return (f"eps_m = {inputs.eps_m:g}, eps_L = {inputs.eps_L:g}, e = {inputs.e:g}, "
                f"{drag} drag")
    return plot.opts.get("title", "") or f"eps_m = {inputs.eps_m:g}, eps_L = {inputs.eps_L:g}"


def _static(obj):
    """Fixed-size copy of a layout for files (responsive plots need a browser window)."""
    def fix(el):
        if el.opts.get().kwargs.get("responsive"):
            return el.opts(responsive=False, width=900, clone=True)
        return el

    return obj.map(fix, [hv.Overlay])


PNG_SCALE = 2  # print resolution of the exported PNG: twice the figure's pixels


def printable(obj, backend: str = "canvas"):
    """``obj`` (a HoloViews layout) rendered for a file: no toolbar, drawn on ``backend``
    ("canvas" for PNG, "svg" for SVG)."""
    from bokeh.models import Plot

    rendered = hv.render(obj, backend="bokeh")
    for model in rendered.select({"type": Plot}):
        model.toolbar_location = None
        model.output_backend = backend
    if hasattr(rendered, "toolbar_location"):  # a grid's shared toolbar
        rendered.toolbar_location = None
    return rendered


def save_figure(obj, out: Path) -> tuple[Path, Path, Path]:
    """Write ``obj`` as standalone HTML (interactive), as PNG at PNG_SCALE times its pixels
    and as SVG, both without the toolbar (Bokeh export through Debian's chromium and
    chromium-driver). Returns (html, png, svg)."""
    from bokeh.io import export_png, export_svg
    from bokeh.io.webdriver import create_chromium_webdriver

    out = Path(out)
    html, png, svg = (out.with_suffix(s) for s in (".html", ".png", ".svg"))
    obj = _static(obj)
    # the files appear together or not at all (app.files.atomic)
    with atomic(html) as html_tmp, atomic(png) as png_tmp, atomic(svg) as svg_tmp:
        hv.save(obj, html_tmp, backend="bokeh", resources="inline")
        # (Bokeh scales a PNG by the browser's device pixel ratio)
        driver = create_chromium_webdriver(
            extra_options=[*CHROMIUM_FLAGS, f"--force-device-scale-factor={PNG_SCALE}"])
        try:
            export_png(printable(obj), filename=str(png_tmp), scale_factor=PNG_SCALE,
                       webdriver=driver)
            export_svg(printable(obj, "svg"), filename=str(svg_tmp), webdriver=driver)
        finally:
            driver.quit()
    return html, png, svg


def _claims_table(rows) -> str:
    def f(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"

    t = plots.cell
    return ("| claim of the Note | the Note states | Note's model | consistent | exact gravity "
            "| lumped tether | unit | verdict |\n|---|---|---|---|---|---|---|---|\n"
            + "\n".join(f"| {t(r['claim'])} | {t(r['stated'])} | {f(r['note_model'])} | "
                        f"{f(r['consistent'])} | {f(r['exact_gravity'])} | {f(r['lumped'])} | "
                        f"{t(r['unit'])} | {t(r['verdict'])} |" for r in rows))


def report(inputs: Inputs = DEFAULT) -> pn.Column:
    """The review report as a Panel layout (sections: parameters, mission, eigen-analysis,
    Fig. 1 and Fig. 2 for the Note's and the consistent model, steady drag pitch,
    feasibility, uncertainty, the lumped-mass tether, claims)."""
    m = inputs.mission()
    p = m.params()
    rows = tm.claims(m)
    md = [
        "# Design review: dual-probe tether",
        f"tethermodel {version('tethermodel')}, {dt.date.today().isoformat()}",
        "## Parameters\n\n| eps_m | eps_L | e | H [km] | atmosphere | lower probe perigee [km] "
        f"| drag |\n|---|---|---|---|---|---|---|\n| {inputs.eps_m} | {inputs.eps_L} | "
        f"{inputs.e} | {inputs.H} | {inputs.atmosphere} | {inputs.probe_altitude} | "
        f"{'on' if inputs.drag else 'off'} |",
        "## Mission\n\n| m1 [kg] | m2 [kg] | M [kg] | L1 [km] | L2 [km] | p [km] | lam | "
        "A1 [m^2] | d [mm] | C_D tether / probes |\n|---|---|---|---|---|---|---|---|---|---|\n"
        f"| {m.m1:g} | {m.m1 * m.eps_m:g} | {m.M:g} | {m.L1 / 1e3:.2f} | {m.L2 / 1e3:.2f} | "
        f"{m.p / 1e3:.1f} | {p.lam:.5f} | {m.area1:g} | {m.tether_diameter * 1e3:g} | "
        f"{m.cd_tether:g} / {m.cd_probe:g} |",
        "## Eigen-analysis (e = 0)\n\n" + plots.modes_table(compute.modes_rows(inputs)),
    ]
    items = [pn.pane.Markdown("\n\n".join(md), sizing_mode="stretch_width")]
    both = [inputs.replace(models=(model,)) for model in ("tidal", "note")]
    for shown in both:
        items.append(pn.pane.Markdown(f"## Fig. 1 ({shown.model} model): perigee samples vs e"))
        items.append(pn.pane.HoloViews(_static(figure("fig1", shown))))
    for shown in both:
        items.append(pn.pane.Markdown(f"## Fig. 2 ({shown.model} model): max |alpha2| over "
                                      "(eps_m, eps_L)"))
        items.append(pn.pane.HoloViews(_static(figure("fig2", shown))))
    summary = compute.drag_summary(inputs)
    items.append(pn.pane.Markdown("## Steady drag pitch and the orbiter's drag budget\n\n"
                                  + plots.drag_table(summary)))
    items.append(pn.pane.Markdown("## Feasibility\n\n" + plots.feasibility_table(
        tm.feasibility(m, inputs.model))))
    items.append(pn.pane.Markdown("## Uncertainty\n\n" + plots.uncertainty_table(
        sensitivities(m, inputs.model), monte_carlo(m, inputs.model, samples=REPORT_SAMPLES))))
    items.append(pn.pane.Markdown(
        "## Beyond the Note: a lumped-mass tether\n\nThe tether with its mass, elasticity "
        "and slack, in 3-D, drag on every element (docs/lumped.md); the claims table below "
        "sets its numbers beside the rigid models'.\n\n"
        + plots.lumped_table(compute.lumped(inputs), compute.lumped_modes(inputs)[0])))
    items.append(pn.pane.HoloViews(_static(figure("lumped", inputs))))
    items.append(pn.pane.Markdown("## Where the Note's claims hold\n\n" + _claims_table(rows)))
    return pn.Column(*items, width=1000)


def save_report(out_dir: Path, inputs: Inputs = DEFAULT) -> Path:
    """Write DIR/report.html, self-contained (inline resources). Returns the file."""
    path = output_dir(out_dir) / "report.html"
    with atomic(path) as tmp:
        report(inputs).save(tmp, resources="inline", title="tethermodel design review")
    return path


def report_bytes(inputs: Inputs) -> io.BytesIO:
    """The report HTML in memory (the dashboard's download button; the last few are kept,
    so a second click on the same inputs costs nothing)."""
    return io.BytesIO(_report_html(inputs))


@functools.lru_cache(maxsize=4)
def _report_html(inputs: Inputs) -> bytes:
    buf = io.StringIO()
    report(inputs).save(buf, resources="inline", title="tethermodel design review")
    return buf.getvalue().encode()
