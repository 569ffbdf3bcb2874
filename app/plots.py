"""The plots (HoloViews elements) and tables (Markdown) built from computed data: one module
serves the dashboard (:mod:`app.views`) and the headless figures and report (:mod:`app.cli`,
:mod:`app.report`)."""

from __future__ import annotations

import functools

import holoviews as hv
import holoviews.plotting.bokeh  # noqa: F401 - registers the bokeh renderer
import numpy as np

from tethermodel.linear import resonance_eps_L

from .compute import DEG

# Canvas, not WebGL (HoloViews' default): in headless chromium without a GPU, copying the
# WebGL canvas took ~380 ms of a ~500 ms redraw of the histories (docs/dashboard.md)
hv.renderer("bokeh").webgl = False

COLORS = {"note": "#d62728", "tidal": "#1f77b4", "exact": "#2ca02c", "eq5": "#9467bd",
          "eq12": "#8c564b", "eq13": "#e377c2", "eq13-D12": "#7f7f7f", "corrected": "#ff7f0e",
          "Note (8)": "#000000"}
LABELS = {"eq5": "Eq. (5) numerics", "eq12": "Eq. (12)", "eq13": "Eq. (13) printed",
          "eq13-D12": "Eq. (13) D12 fix", "corrected": "corrected O(e, eps_L)"}
ANGLES = {1: "alpha1 [deg]", 2: "alpha2 [deg]", 3: "alpha1 - alpha2 [deg]"}


def history(curves: dict, j: int) -> hv.Overlay:
    """alpha1 (j=1), alpha2 (2) or their difference (3) vs orbits for each named curve
    (name -> (orbits, alpha1 [deg], alpha2 [deg]))."""
    items = []
    for name, (t, a1, a2) in curves.items():
        y = {1: a1, 2: a2, 3: a1 - a2}[j]
        items.append(hv.Curve((t, y), "orbits", ANGLES[j], label=LABELS.get(name, name)).opts(
            color=COLORS[name], line_dash="dashed" if name in LABELS else "solid"))
    return hv.Overlay(items).opts(height=220, responsive=True, legend_position="right",
                                  show_grid=True, framewise=True)


def mode_chain(rows, j: int) -> hv.Overlay:
    """Mode j (0 slow, 1 fast) drawn as the chain orbiter - probe 1 - probe 2 per model;
    rows as :func:`app.compute.modes_rows` (model, w1, w2, ratio1, ratio2)."""
    items, nodes = [], []
    for r in rows[:3]:
        a1, a2 = 1.0, r[3 + j]
        scale = 0.3 / max(abs(a1), abs(a2))
        a1, a2 = a1 * scale, a2 * scale
        L2 = 0.25  # lower link drawn at 0.25 L1: not to scale
        x = [0, -np.sin(a1), -np.sin(a1) - L2 * np.sin(a2)]
        y = [0, -np.cos(a1), -np.cos(a1) - L2 * np.cos(a2)]
        items.append(hv.Curve((x, y), "along-track [L1]", "radial [L1]", label=r[0])
                     .opts(color=COLORS[r[0]]))
        nodes += zip(x, y, strict=True)
    # the bodies of every model as one glyph (one per model cost 30 ms more per redraw)
    items.append(hv.Scatter(nodes, "along-track [L1]", "radial [L1]").opts(color="black",
                                                                          size=6))
    return hv.Overlay(items).opts(title=f"mode {j + 1} (L2 not to scale)", height=300, width=260,
                                  show_legend=j == 1, xlim=(-0.45, 0.45), ylim=(-1.3, 0.05))


def omegas(grid, curves: dict, eps_L: float, rows) -> hv.Overlay:
    """omega1, omega2 vs eps_L per model with the current point."""
    items = []
    for name, (w1, w2) in curves.items():
        dash = "dashed" if name.startswith("Note") else "solid"
        # both branches as one line, broken by a NaN: one glyph per model
        x, w = np.r_[grid, np.nan, grid], np.r_[w1, np.nan, w2]
        items.append(hv.Curve((x, w), "eps_L", "omega [n]", label=name)
                     .opts(color=COLORS[name], line_dash=dash))
    now = [(eps_L, r[k]) for r in rows[:3] for k in (1, 2)]
    items.append(hv.Scatter(now, label="current").opts(color="black", size=8))
    return hv.Overlay(items).opts(logx=True, logy=True, height=300, responsive=True,
                                  show_grid=True, legend_position="right", framewise=True)


def _points(x, y) -> tuple:
    """(x, y), or one NaN point when there are none: Bokeh draws no legend symbol for an
    empty glyph, and a NaN point is drawn nowhere else."""
    return (x, y) if len(x) else (np.array([np.nan]), np.array([np.nan]))


def bifurcation(data: dict, j: int, e: float | None, title: str = "") -> hv.Overlay:
    """Perigee samples of alpha_{j+1} vs e; data: {drag: (e values, states, irregular)}."""
    label = f"alpha{j + 1} at perigee [deg]"
    items = []
    for drag, (es, st, bad) in data.items():
        ee = np.repeat(es, st.shape[1])
        yy = st[:, :, j].ravel() * DEG
        b = np.repeat(bad, st.shape[1])
        ok = ~b & np.isfinite(yy)
        irr = b & np.isfinite(yy) & (np.abs(yy) < 90)
        name = "with drag" if drag else "no drag"
        items.append(hv.Scatter(_points(ee[ok], yy[ok]), "e", label, label=name).opts(
            color="#d62728" if drag else "#1f77b4", size=2))
        items.append(hv.Scatter(_points(ee[irr], yy[irr]), "e", label,
                                label=f"{name}: chaotic / tumbled").opts(
            color="#aaaaaa" if drag else "#555555", marker="x", size=3))
    if e is not None:
        items.append(hv.VLine(e).opts(color="black", line_dash="dotted"))
    return hv.Overlay(items).opts(height=260, responsive=True, show_grid=True, title=title,
                                  legend_position="right", framewise=True)


# the parameter map's frame (also of the dashboard's map-and-marker overlay)
# the legend below the map, so that it covers no cell; dark, so that the white resonance
# lines show in it as on the map
MAP_OPTS = {"height": 420, "responsive": True, "xlim": (0.2, 1.0), "ylim": (0.01, 0.3),
            "legend_position": "bottom",
            "legend_opts": {"background_fill_color": "#404040", "background_fill_alpha": 1.0,
                            "label_text_color": "white"}}


def parameter_map(xs, ys, amax, model: str, title: str,
                  current: tuple[float, float] | None = None) -> hv.Overlay:
    """Max |alpha2| [deg] over (eps_m, eps_L), with the resonance curves of the Note's model."""
    items = [hv.QuadMesh((xs, ys, amax), ["eps_m", "eps_L"], "max |alpha2| [deg]").opts(
        cmap="viridis", colorbar=True, tools=["hover"], framewise=True)]
    if model == "note":
        items.extend(_resonance_curves())
    if current is not None:
        items.append(marker(*current))
    return hv.Overlay(items).opts(title=title, **MAP_OPTS)


@functools.lru_cache(maxsize=1)
def _resonance_curves() -> tuple[hv.Curve, hv.Curve]:
    """The resonance omega1 = 1 of the Note's model over the map's eps_m range, exact and
    to the Note's first order (built once: they depend on nothing, and building them took
    5 ms of every map redraw)."""
    em = np.linspace(0.2, 1.0, 50)
    return (hv.Curve((em, [resonance_eps_L(x) for x in em]), "eps_m", "eps_L",
                     label="resonance omega1 = 1 (exact, D14)").opts(color="white", line_width=2),
            hv.Curve((em, [resonance_eps_L(x, order="first") for x in em]), "eps_m", "eps_L",
                     label="resonance, Note's first order").opts(color="white", line_dash="dashed"))


def marker(eps_m: float, eps_L: float) -> hv.Scatter:
    """The current (eps_m, eps_L) on the parameter map."""
    return hv.Scatter([(eps_m, eps_L)], "eps_m", "eps_L", label="current").opts(
        color="red", size=10, marker="x")


def density(h, rho, alts) -> hv.Overlay:
    """Density profile [kg/m^3] vs altitude [km] with the probes' perigee altitudes [m]."""
    prof = hv.Curve((rho, h), "density [kg/m^3]", "altitude [km]", label="density")
    marks = [hv.HLine(a / 1e3).opts(color=c, line_dash="dashed")
             for a, c in zip(alts, ("#1f77b4", "#d62728"), strict=True)]
    return hv.Overlay([prof, *marks]).opts(
        logx=True, height=320, responsive=True, show_grid=True, framewise=True,
        title="probe 1 (blue) and probe 2 (red) at perigee")


def modes_table(rows) -> str:
    """Markdown table of :func:`app.compute.modes_rows`."""
    return ("| model | omega1 [n] | omega2 [n] | alpha2/alpha1 mode 1 | mode 2 |\n"
            "|---|---|---|---|---|\n"
            + "\n".join(f"| {r[0]} | {r[1]:.4f} | {r[2]:.4f} | {r[3]:.3f} | {r[4]:.2f} |"
                        for r in rows))


def drag_table(summary) -> str:
    """Markdown table of the steady pitch from :func:`app.compute.drag_summary`."""
    _, _, _, rows, ratios, H_local = summary
    return ("Steady pitch on a circular orbit at this perigee "
            f"(local scale height {H_local / 1e3:.1f} km):\n\n"
            "| model | small-angle alpha1 | alpha2 | nonlinear alpha1 | alpha2 |\n"
            "|---|---|---|---|---|\n"
            + "\n".join(f"| {r[0]} | {r[1]:.2f} deg | {r[2]:.2f} deg | {r[3]:.2f} deg | "
                        f"{r[4]:.2f} deg |" for r in rows)
            + "\n\nRatio alpha2/alpha1: Note's printed formula "
            f"**{ratios['printed']:.3f}**, Note's model **{ratios['note']:.3f}**, "
            f"consistent physics **{ratios['consistent']:.3f}**.")
