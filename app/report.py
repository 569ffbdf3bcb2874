"""The design-review report and the headless figures (shared by the CLI and the dashboard)."""

from __future__ import annotations

import datetime as dt
import io
import math
from importlib.metadata import version
from pathlib import Path

import holoviews as hv
import numpy as np
import panel as pn

import tethermodel as tm

from . import compute, plots
from .files import atomic, output_dir
from .state import make_mission

FIGURES = ("fig1", "fig2", "modes", "history")
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]


def figure(name: str, *, eps_m=0.5, eps_L=0.02, e=0.005, H=10.0, atmosphere="exponential",
           probe_altitude=130.0, model="note", drag=True, orbits=10, strobe_orbits=60):
    """The dashboard's plot ``name`` (fig1, fig2, modes, history) as one HoloViews layout."""
    if name == "fig1":
        data = compute.bifurcation(model, eps_m, eps_L, H, atmosphere, probe_altitude,
                                   strobe_orbits, compute.e_max(e))
        title = f"Fig. 1, {model} model, zero initial conditions"
        return hv.Layout([plots.bifurcation(data, 0, e, title).element(),
                          plots.bifurcation(data, 1, e).element()]).cols(1)
    if name == "fig2":
        xs, ys, amax, tumbled = compute.parameter_map(model, e, H, atmosphere, probe_altitude,
                                                      drag)
        title = (f"Fig. 2, {model} model, e = {e:g}, {'with' if drag else 'no'} drag, "
                 f"{int(tumbled.sum())} tumbled cells blank")
        return hv.Layout([plots.parameter_map(xs, ys, amax, model, title,
                                              (eps_m, eps_L)).element()])
    if name == "modes":
        lam = make_mission(eps_m, eps_L, 0.0, H, atmosphere, probe_altitude).params().lam
        rows = compute.modes_rows(eps_m, eps_L, lam)
        grid, curves = compute.omega_curves(eps_m, lam)
        return hv.Layout([plots.mode_chain(rows, 0).element(),
                          plots.mode_chain(rows, 1).element(),
                          plots.omegas(grid, curves, eps_L, rows).element()]).cols(2)
    if name == "history":
        curves = {m: compute.history(m, eps_m, eps_L, e, H, atmosphere, probe_altitude, drag,
                                     orbits, 0.0, 0.0) for m in ("note", "tidal")}
        return hv.Layout([plots.history(curves, j).element() for j in (1, 2, 3)]).cols(1)
    raise ValueError(f"figure must be one of {', '.join(FIGURES)}, got {name!r}")


def _static(obj):
    """Fixed-size copy of a layout for files (responsive plots need a browser window)."""
    def fix(el):
        if el.opts.get().kwargs.get("responsive"):
            return el.opts(responsive=False, width=900, clone=True)
        return el

    return obj.map(fix, [hv.Overlay])


def save_figure(obj, out: Path) -> tuple[Path, Path]:
    """Write ``obj`` as standalone HTML and as PNG (Bokeh export through Debian's chromium
    and chromium-driver). Returns (html, png)."""
    from bokeh.io import export_png
    from bokeh.io.webdriver import create_chromium_webdriver

    out = Path(out)
    html, png = out.with_suffix(".html"), out.with_suffix(".png")
    obj = _static(obj)
    # both files appear together or not at all (app.files.atomic)
    with atomic(html) as html_tmp, atomic(png) as png_tmp:
        hv.save(obj, html_tmp, backend="bokeh", resources="inline")
        driver = create_chromium_webdriver(extra_options=CHROMIUM_FLAGS)
        try:
            export_png(hv.render(obj, backend="bokeh"), filename=str(png_tmp),
                       webdriver=driver)
        finally:
            driver.quit()
    return html, png


def claims(*, eps_m=0.5, eps_L=0.02, e=0.005, H=10.0, atmosphere="exponential",
           probe_altitude=130.0, feasibility_orbits=20) -> list[dict]:
    """The Note's claims, each with the number that decides it (docs/reproducing-the-note.md)."""
    m = make_mission(eps_m, eps_L, e, H, atmosphere, probe_altitude)
    p = m.params()
    note, tidal, exact = (tm.modes(p, k) for k in ("note", "tidal", "exact"))
    out = [
        {"claim": "slow-mode amplitude ratio alpha2/alpha1 about 4 (Eq. (9), Sec. IV)",
         "note_model": note.ratio[0], "consistent": tidal.ratio[0], "exact_gravity": exact.ratio[0],
         "verdict": "holds for the Note's model only; consistent gravity gives a rigid (1, 1) "
                    "swing"},
        {"claim": "omega1 slightly below sqrt(3) (Eq. (8))", "note_model": note.omega[0],
         "consistent": tidal.omega[0], "exact_gravity": exact.omega[0],
         "verdict": "artefact of the truncated potential (D4, D16): consistent omega1 = sqrt(3)"},
        {"claim": "eccentricity resonance at eps_L = 0.26 for eps_m = 1",
         "note_model": tm.resonance_eps_L(1.0),
         "first_order": tm.resonance_eps_L(1.0, order="first"),
         "consistent": math.nan,
         "verdict": "first-order artefact (D14): the Note's own model resonates at 0.531; the "
                    "consistent model has no such resonance"},
    ]
    amp = {}
    for model in ("note", "tidal"):
        b = tm.bifurcation(p, [0.001, 0.005, 0.01], 100, model=model)
        amp[model] = (float(np.nanmax(np.abs(b.states[:, :, :2]))) * compute.DEG,
                      bool(b.regular.all()))
    out.append({"claim": "bounded motion for small e (e <= 0.01, from rest, 100 orbits)",
                "note_model": amp["note"][0], "consistent": amp["tidal"][0],
                "verdict": "holds" if amp["note"][1] and amp["tidal"][1] else
                           "does not hold for every model", "unit": "max |alpha| [deg]"})
    feas = {}
    for model in ("note", "tidal"):
        try:
            feas[model] = tm.lowest_probe_altitude(m, feasibility_orbits, model=model,
                                                   tol=1e3) / 1e3
        except ValueError:
            feas[model] = math.nan
    out.append({"claim": "a dual probe reaches about 130 km (lowest bounded perigee altitude)",
                "note_model": feas["note"], "consistent": feas["tidal"], "unit": "km",
                "verdict": "feasible at 130 km" if max(feas.values()) <= 130 else
                           "not feasible at 130 km for every model"})
    sn, st = tm.steady_pitch(m, "note"), tm.steady_pitch(m, "tidal")
    out.append({"claim": "drag makes the lower probe pitch more than the upper one",
                "note_model": sn.alpha2 / sn.alpha1, "consistent": st.alpha2 / st.alpha1,
                "unit": "steady alpha2/alpha1",
                "verdict": "holds for the Note's model; consistent physics: the lower link "
                           "leans less" if st.alpha2 < st.alpha1 else "holds"})
    return out


def _claims_table(rows) -> str:
    def f(x):
        return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"
    return ("| claim of the Note | Note's model | consistent | verdict |\n|---|---|---|---|\n"
            + "\n".join(f"| {r['claim']} | {f(r.get('note_model'))} | {f(r.get('consistent'))} "
                        f"| {r['verdict']} |" for r in rows))


def report(*, eps_m=0.5, eps_L=0.02, e=0.005, H=10.0, atmosphere="exponential",
           probe_altitude=130.0, strobe_orbits=60) -> pn.Column:
    """The review report as a Panel layout (sections: parameters, mission, eigen-analysis,
    Fig. 1 and Fig. 2 for both models, steady drag pitch, feasibility, claims)."""
    m = make_mission(eps_m, eps_L, e, H, atmosphere, probe_altitude)
    p = m.params()
    kw = {"eps_m": eps_m, "eps_L": eps_L, "e": e, "H": H, "atmosphere": atmosphere,
          "probe_altitude": probe_altitude}
    rows = claims(**kw)
    feas = rows[4]
    md = [
        "# Design review: dual-probe tether",
        f"tethermodel {version('tethermodel')}, {dt.date.today().isoformat()}",
        "## Parameters\n\n| eps_m | eps_L | e | H [km] | atmosphere | lower probe perigee [km] |"
        f"\n|---|---|---|---|---|---|\n| {eps_m} | {eps_L} | {e} | {H} | {atmosphere} | "
        f"{probe_altitude} |",
        "## Mission\n\n| m1 [kg] | m2 [kg] | M [kg] | L1 [km] | L2 [km] | p [km] | lam | "
        "A1 [m^2] | d [mm] | C_D tether / probes |\n|---|---|---|---|---|---|---|---|---|---|\n"
        f"| {m.m1:g} | {m.m1 * m.eps_m:g} | {m.M:g} | {m.L1 / 1e3:.2f} | {m.L2 / 1e3:.2f} | "
        f"{m.p / 1e3:.1f} | {p.lam:.5f} | {m.area1:g} | {m.tether_diameter * 1e3:g} | "
        f"{m.cd_tether:g} / {m.cd_probe:g} |",
        "## Eigen-analysis (e = 0)\n\n" + plots.modes_table(compute.modes_rows(eps_m, eps_L,
                                                                              p.lam)),
    ]
    items = [pn.pane.Markdown("\n\n".join(md), sizing_mode="stretch_width")]
    for model in ("note", "tidal"):
        items.append(pn.pane.Markdown(f"## Fig. 1 ({model} model): perigee samples vs e"))
        items.append(pn.pane.HoloViews(_static(figure("fig1", model=model, strobe_orbits=
                                                     strobe_orbits, **kw))))
    for model in ("note", "tidal"):
        items.append(pn.pane.Markdown(f"## Fig. 2 ({model} model): max |alpha2| over "
                                      "(eps_m, eps_L)"))
        items.append(pn.pane.HoloViews(_static(figure("fig2", model=model, **kw))))
    summary = compute.drag_summary(eps_m, eps_L, H, atmosphere, probe_altitude)
    items.append(pn.pane.Markdown("## Steady drag pitch\n\n" + plots.drag_table(summary)))
    items.append(pn.pane.Markdown(
        "## Feasibility\n\nLowest perigee altitude of the lower probe with bounded motion "
        f"(from rest, 20 orbits, 1 km resolution): Note's model {feas['note_model']:.1f} km, "
        f"consistent {feas['consistent']:.1f} km."))
    items.append(pn.pane.Markdown("## Where the Note's claims hold\n\n" + _claims_table(rows)))
    return pn.Column(*items, width=1000)


def save_report(out_dir: Path, **kw) -> Path:
    """Write DIR/report.html, self-contained (inline resources). Returns the file."""
    path = output_dir(out_dir) / "report.html"
    with atomic(path) as tmp:
        report(**kw).save(tmp, resources="inline", title="tethermodel design review")
    return path


def report_bytes(**kw) -> io.BytesIO:
    """The report HTML in memory (the dashboard's download button)."""
    buf = io.StringIO()
    report(**kw).save(buf, resources="inline", title="tethermodel design review")
    return io.BytesIO(buf.getvalue().encode())
