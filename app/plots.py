"""The plots and tables (Markdown) built from computed data: one module serves the
dashboard (:mod:`app.views`) and the headless figures and report (:mod:`app.cli`,
:mod:`app.report`).

A plot is a :class:`Plot`: its layers as plain arrays (:class:`Layer`, each named by the
HoloViews element type it is: Curve, Scatter, QuadMesh, Image, VLine, HLine, with that
element's options as its style) and its frame options. One renderer draws it, for the
dashboard and for every file (:func:`app.live.draw`); a dashboard redraw of a plot with the
same layers writes the arrays into the drawn figure (docs/dashboard.md says why Bokeh
directly and not HoloViews' rendering).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import holoviews as hv
import numpy as np

import tethermodel as tm
from tethermodel.linear import resonance_eps_L
from tethermodel.review import reads_H

from .compute import DEG

# the models drawn side by side, in the registry's order (tethermodel.models), then the
# overlays; a model added to the registry takes the next colour of MODEL_PALETTE
MODEL_PALETTE = ("#d62728", "#1f77b4", "#2ca02c", "#bcbd22", "#393b79")
COLORS = {**{m: MODEL_PALETTE[i % len(MODEL_PALETTE)] for i, m in enumerate(tm.NONLINEAR_MODELS)},
          "eq5": "#9467bd",
          "eq12": "#8c564b", "eq13": "#e377c2", "eq13-D12": "#7f7f7f", "corrected": "#ff7f0e",
          "Note (8)": "#000000", "lumped": "#17becf"}
# the lumped tether's mode kinds (tethermodel.lumped.ChainModes.kind)
KIND_COLORS = {"pendulum": "#1f77b4", "roll": "#d62728", "string": "#7f7f7f",
               "axial": "#2ca02c"}
LABELS = {"eq5": "Eq. (5) numerics", "eq12": "Eq. (12)", "eq13": "Eq. (13) printed",
          "eq13-D12": "Eq. (13) D12 fix", "corrected": "corrected O(e, eps_L)"}
# typeset names (Unicode; it has no subscript capital L, so eps_L is written with a small
# one) and each axis as a (data column, label with its unit) dimension
ALPHA = {1: "α₁", 2: "α₂"}
EPS_M, EPS_L = "εₘ", "εₗ"
ANGLES = {1: ("alpha1", "α₁ [deg]"), 2: ("alpha2", "α₂ [deg]"),
          3: ("alpha1 - alpha2", "α₁ − α₂ [deg]")}
ORBITS = ("orbits", "time [orbits]")
OMEGA = ("omega", "ω/n [-]")
EPS_L_AXIS = ("eps_L", f"{EPS_L} = L₂/L₁ [-]")


def caption(inputs, *extra: str) -> str:
    """A title's parameters: model(s), the ratios, e, the air (:func:`air`), the lower
    probe's altitude and ``extra`` (the orbits, a grid) of ``inputs`` (an
    :class:`app.inputs.Inputs`)."""
    parts = [f"{', '.join(inputs.models)}", f"{EPS_M} = {inputs.eps_m:g}",
             f"{EPS_L} = {inputs.eps_L:g}", f"e = {inputs.e:g}", air(inputs),
             f"lower probe {inputs.probe_altitude:g} km", *extra]
    return ", ".join(parts)


def air(inputs, named: bool = False) -> str:
    """A title's atmosphere: its scale height where it reads one (the exponential air;
    ``named``: its name too), else its name (the standard atmospheres have their own
    scale heights)."""
    if not reads_H(inputs.atmosphere):
        return f"{inputs.atmosphere} air"
    return f"{inputs.atmosphere} air, " * named + f"H = {inputs.H:g} km"


# A title's line lengths [characters]: a plot of a two-column row and a full-width one. At a
# 1280 px window they leave about 316 and 700-740 px between the frame's left edge and the
# toolbar; the titles (bold, 1.15 em) average 7.9 px a character (tests/test_server.py
# measures every title in the browser)
NARROW, WIDE = 38, 84


def wrap_title(text: str, chars: int) -> str:
    """``text`` in lines of at most ``chars`` characters, broken after the first ": " (the
    headline) and after ", " between parameters; a part longer than ``chars`` is broken
    between words, and a word longer than ``chars`` keeps a line of its own. Only spaces
    become line breaks; a text that fits stays one line."""
    if len(text) <= chars:
        return text
    head, sep, rest = text.partition(": ")
    if not sep:
        return "\n".join(_fill(text.split(", "), chars))
    return "\n".join(_fill([head + ":"], chars) + _fill(rest.split(", "), chars))


def _fill(pieces: list[str], chars: int) -> list[str]:
    """The lines of ``pieces`` (joined by ", " in the text), filled greedily."""
    lines: list[str] = []
    line = None
    for k, piece in enumerate(pieces):
        piece += "," if k < len(pieces) - 1 else ""
        for word in [piece] if len(piece) <= chars else piece.split(" "):
            if line is None:
                line = word
            elif len(line) + 1 + len(word) > chars:
                lines.append(line)
                line = word
            else:
                line = f"{line} {word}"
    return [*lines, line or ""]


MESHES = (hv.QuadMesh, hv.Image)  # layers of (x, y, z): cells coloured by z


@dataclass(frozen=True, eq=False)
class Layer:
    """One layer of a plot: a HoloViews element type (what it draws) and its data.

    ``data`` is (x, y) arrays for a Curve or Scatter, (x, y, z) for a QuadMesh or an Image
    (a regular grid; z of shape
    (y, x)), or the position of a VLine or HLine; ``dims`` are the key and value dimension
    names; ``style`` the element's options."""

    kind: type
    data: object
    dims: tuple[str, ...] = ()
    label: str = ""
    style: dict = field(default_factory=dict)
    # whether the legend lists the layer (None: while it draws something); a legend entry
    # for what another layer draws (the classes of a rasterised scatter) says so itself
    legend: bool | None = None

    @property
    def drawn(self) -> bool:
        """Whether the layer draws anything (a Curve or Scatter of only NaN points does not;
        it keeps its place so that a redraw pushes, and the legend leaves it out)."""
        if self.kind not in (hv.Curve, hv.Scatter):
            return True
        return bool(np.any(np.isfinite(np.asarray(self.data[1], dtype=float))))

    @property
    def listed(self) -> bool:
        """Whether the legend lists the layer."""
        return self.drawn if self.legend is None else self.legend


@dataclass(frozen=True, eq=False)
class Plot:
    """A plot: its layers, drawn in order, and the frame options (size, axes, legend)."""

    layers: tuple[Layer, ...]
    opts: dict


def _xy(kind: type, x, y, dims: tuple[str, str], label: str = "", *,
        legend: bool | None = None, **style) -> Layer:
    """A Curve or Scatter layer of float arrays x, y (``legend``: :attr:`Layer.legend`)."""
    return Layer(kind, (np.asarray(x, dtype=float), np.asarray(y, dtype=float)), dims, label,
                 style, legend)


def history(curves: dict, j: int, title: str = "") -> Plot:
    """alpha1 (j=1), alpha2 (2) or their difference (3) vs orbits for each named curve
    (name -> (orbits, alpha1 [deg], alpha2 [deg]))."""
    layers = []
    for name, (t, a1, a2) in curves.items():
        y = {1: a1, 2: a2, 3: a1 - a2}[j]
        layers.append(_xy(hv.Curve, t, y, (ORBITS, ANGLES[j]), LABELS.get(name, name),
                          color=COLORS[name],
                          line_dash="dashed" if name in LABELS else "solid"))
    return Plot(tuple(layers), {"height": 220, "responsive": True, "legend_position": "right",
                                "show_grid": True, "framewise": True,
                                "title": wrap_title(title, WIDE)})


CHAIN = (("along-track", "along-track [L₁]"), ("radial", "radial [L₁]"))
# the tidal model drawn wider, so that it shows beside the exact one where they coincide
WIDTHS = {"tidal": 4}
# the log axes' labelled ticks: the design region of eps_L, and omega around sqrt(3) and
# up to the fast modes, with omega = 1 (the orbital rate, the resonance) drawn as a line
EPS_L_TICKS = [0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5]
OMEGA_TICKS = [1, 1.5, 2, 3, 5, 10, 20]


def mode_chain(rows, j: int) -> Plot:
    """Mode j (0 slow, 1 fast) drawn as the chain orbiter - probe 1 - probe 2 per model;
    rows as :func:`app.compute.modes_rows` (model, w1, w2, ratio1, ratio2)."""
    layers, nodes = [], []
    for r in _model_rows(rows):
        a1, a2 = 1.0, r[3 + j]
        scale = 0.3 / max(abs(a1), abs(a2))
        a1, a2 = a1 * scale, a2 * scale
        L2 = 0.25  # lower link drawn at 0.25 L1: not to scale
        x = [0, -np.sin(a1), -np.sin(a1) - L2 * np.sin(a2)]
        y = [0, -np.cos(a1), -np.cos(a1) - L2 * np.cos(a2)]
        layers.append(_xy(hv.Curve, x, y, CHAIN, r[0], color=COLORS[r[0]],
                          line_width=WIDTHS.get(r[0], 2)))
        nodes.append((x, y))
    # the bodies of every model as one glyph (one per model cost 30 ms more per redraw)
    layers.append(_xy(hv.Scatter, np.concatenate([n[0] for n in nodes]),
                      np.concatenate([n[1] for n in nodes]), CHAIN, color="black", size=6))
    # equal scales on both axes (angles drawn true): a square frame spanning 1.35 L1 each way
    return Plot(tuple(layers), {"title": f"mode {j + 1} (L₂ drawn 0.25 L₁)", "height": 300,
                                "width": 300, "show_legend": j == 1, "xlim": (-0.675, 0.675),
                                "ylim": (-1.3, 0.05), "data_aspect": 1})


def _model_rows(rows) -> list:
    """The rows of :func:`app.compute.modes_rows` that are the models' (not the Note's
    closed forms)."""
    return [r for r in rows if r[0] in tm.NONLINEAR_MODELS]


def omegas(grid, curves: dict, eps_L: float, rows) -> Plot:
    """omega1, omega2 vs eps_L per model with the current point."""
    layers = []
    for name, (w1, w2) in curves.items():
        dash = "dashed" if name.startswith("Note") else "solid"
        # both branches as one line, broken by a NaN: one glyph per model
        layers.append(_xy(hv.Curve, np.r_[grid, np.nan, grid], np.r_[w1, np.nan, w2],
                          (EPS_L_AXIS, OMEGA), name, color=COLORS[name], line_dash=dash,
                          line_width=WIDTHS.get(name, 2)))
    now = np.array([r[k] for r in _model_rows(rows) for k in (1, 2)])
    layers.append(_xy(hv.Scatter, np.full(now.size, eps_L), now, (EPS_L_AXIS, OMEGA),
                      "current", color="black", size=8))
    layers.append(Layer(hv.HLine, 1.0, style={"color": "gray", "line_dash": "dotted"}))
    return Plot(tuple(layers), {"logx": True, "logy": True, "height": 300, "responsive": True,
                                "show_grid": True, "legend_position": "right",
                                "framewise": True, "xticks": EPS_L_TICKS,
                                "yticks": OMEGA_TICKS})


def _points(x, y) -> tuple:
    """(x, y), or one NaN point when there are none (a layer that draws nothing keeps its
    glyph, and the legend leaves it out: :attr:`Layer.drawn`)."""
    return (x, y) if len(x) else (np.array([np.nan]), np.array([np.nan]))


# Fig. 1's panels with more samples than this are drawn as an image of RASTER_ROWS rows of
# alpha x a column per e, each cell coloured by the samples in it: a browser painted 8
# scatters of 40,200 samples (the finest stage of two models) in 1.5-2.2 s, a marker at a
# time (docs/dashboard.md)
RASTER_SAMPLES = 10_000
RASTER_ROWS = 300
# a cell's colour, by code (the image's values): the class of the samples in it drawn last,
# in the scatters' order (with drag, its chaotic / tumbled samples, no drag, its chaotic /
# tumbled samples), and the scatters' colours
RASTER_CLASSES = (("with drag", "#d62728"), ("with drag: chaotic / tumbled", "#aaaaaa"),
                  ("no drag", "#1f77b4"), ("no drag: chaotic / tumbled", "#555555"))


def _samples(data: dict, j: int) -> dict:
    """{drag: (e, alpha_{j+1} [deg] of the regular samples, e, alpha of the chaotic /
    tumbled ones within 90 deg)} of Fig. 1's data."""
    out = {}
    for drag, (es, st, bad) in data.items():
        ee = np.repeat(es, st.shape[1])
        yy = st[:, :, j].ravel() * DEG
        b = np.repeat(bad, st.shape[1])
        ok = ~b & np.isfinite(yy)
        irr = b & np.isfinite(yy) & (np.abs(yy) < 90)
        out[drag] = (ee[ok], yy[ok], ee[irr], yy[irr])
    return out


def raster(data: dict, j: int, ylim: tuple[float, float]) -> tuple:
    """Fig. 1's samples of alpha_{j+1} as an image: (e values (the columns), alpha [deg] at
    the centres of RASTER_ROWS rows over ``ylim``, codes (rows, columns): NaN where no
    sample falls, else the index in RASTER_CLASSES of the last class drawn there). The e
    values must be evenly spaced (Fig. 1's are)."""
    es = np.asarray(next(iter(data.values()))[0], float)
    lo, hi = ylim
    codes = np.full((RASTER_ROWS, es.size), np.nan)
    samples = _samples(data, j)
    for drag in sorted(samples, key=lambda d: not d):
        e_ok, y_ok, e_irr, y_irr = samples[drag]
        for code, ee, yy in ((_code(drag, False), e_ok, y_ok), (_code(drag, True), e_irr, y_irr)):
            inside = (yy >= lo) & (yy <= hi)
            col = np.rint((ee[inside] - es[0]) / (es[-1] - es[0]) * (es.size - 1)).astype(int)
            row = np.minimum(((yy[inside] - lo) / (hi - lo) * RASTER_ROWS).astype(int),
                             RASTER_ROWS - 1)
            codes[row, col] = code
    return es, np.linspace(lo, hi, 2 * RASTER_ROWS + 1)[1::2], codes


def _code(drag: bool, irregular: bool) -> int:
    """The code in RASTER_CLASSES of a drag setting's regular or irregular samples."""
    return 2 * (not drag) + irregular


def bifurcation(data: dict, j: int, e: float | None, title: str = "",
                legend: bool = True, ylim: tuple[float, float] | None = None) -> Plot:
    """Perigee samples of alpha_{j+1} vs e; data: {drag: (e values, states, irregular)}.
    With drag as small red dots drawn first, without as blue rings over them (neither hides
    the other); the chaotic / tumbled samples only when there are some; the current e as a
    thin line that hides no sample. With more than RASTER_SAMPLES samples of a drag
    setting, the samples are drawn as an image (:func:`raster`: a cell shows the class drawn
    last in it, no drag over with drag) under the scatters, which are then empty and listed
    while they would hold samples; else the image is transparent. (Both always, so that
    every stage pushes into one figure.)"""
    dims = (("e", "e [-]"), (f"alpha{j + 1}", f"{ALPHA[j + 1]} at perigee [deg]"))
    samples = _samples(data, j)
    es = next(iter(data.values()))[0]
    dense = len(es) > 1 and max(st.size // 4 for _, st, _ in data.values()) > RASTER_SAMPLES
    if dense:
        limits = ylim or span(np.concatenate([np.r_[s[1], s[3]] for s in samples.values()]))
        xs, ys, codes = raster(data, j, limits)
    else:  # (transparent cells, where a push of a coarse stage leaves them: it sends none)
        xs, ys, codes = np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.full((2, 2), np.nan)
    layers = [Layer(hv.Image, (xs, ys, codes), (*dims, ("class", "class")),
                    style={"cmap": [c for _, c in RASTER_CLASSES],
                           "clim": (-0.5, len(RASTER_CLASSES) - 0.5)})]
    none = (np.array([np.nan]), np.array([np.nan]))
    for drag, (e_ok, y_ok, e_irr, y_irr) in sorted(samples.items(), key=lambda kv: not kv[0]):
        name = "with drag" if drag else "no drag"
        style = ({"color": "#d62728", "size": 2} if drag else
                 {"color": "#1f77b4", "size": 4, "fill_alpha": 0.0})
        # (listed as a scatter would be: while it holds samples, so that the legend, whose
        # change the browser lays the page out for, changes with the data, not the stage)
        layers.append(_xy(hv.Scatter, *(none if dense else _points(e_ok, y_ok)), dims, name,
                          legend=bool(len(e_ok)) if dense else None, **style))
        # (always a layer, so that a redraw pushes; listed only when it holds samples)
        layers.append(_xy(hv.Scatter, *(none if dense else _points(e_irr, y_irr)), dims,
                          f"{name}: chaotic / tumbled", legend=bool(len(e_irr)) if dense else None,
                          color="#aaaaaa" if drag else "#555555", marker="x", size=3))
    if e is not None:
        layers.append(Layer(hv.VLine, float(e), style={"color": "black", "line_dash": "dotted",
                                                        "line_width": 1, "alpha": 0.6}))
    opts = {"height": 260, "responsive": True, "show_grid": True,
            "title": wrap_title(title, NARROW), "legend_position": "right", "framewise": True,
            "show_legend": legend}
    if ylim is not None:  # (the columns of Fig. 1 share it)
        opts["ylim"] = ylim
    return Plot(tuple(layers), opts)


def fig1_ylim(datas: list, j: int) -> tuple[float, float]:
    """The axis of alpha_{j+1} [deg] that Fig. 1's columns share: the extent of every drawn
    sample (finite, within 90 deg) of the models' data ``datas`` (each as
    :func:`bifurcation` takes it), padded as :func:`span` pads."""
    y = np.concatenate([st[:, :, j].ravel() * DEG for data in datas for _, st, _ in data.values()])
    return span(y[np.abs(y) < 90])


def span(y: np.ndarray) -> tuple[float, float]:
    """The extent of the finite values y, padded by a tenth on each side (a scatter's
    padding), or (-1, 1)."""
    y = y[np.isfinite(y)]
    lo, hi = (float(y.min()), float(y.max())) if y.size else (-1.0, 1.0)
    if hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    return lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo)


def phase(data: dict, j: int, title: str = "") -> Plot:
    """The perigee states (alpha_{j+1}, its rate) at one e; data: {drag: states (n, 4)}."""
    dims = ((f"alpha{j + 1}", f"{ALPHA[j + 1]} at perigee [deg]"),
            (f"dalpha{j + 1}", f"d{ALPHA[j + 1]}/dθ at perigee [deg/rad]"))
    layers = []
    for drag, st in sorted(data.items(), key=lambda kv: not kv[0]):
        x, y = st[:, j] * DEG, st[:, 2 + j] * DEG
        ok = np.isfinite(x) & np.isfinite(y)
        style = ({"color": "#d62728", "size": 3} if drag else
                 {"color": "#1f77b4", "size": 5, "fill_alpha": 0.0})
        layers.append(_xy(hv.Scatter, *_points(x[ok], y[ok]), dims,
                          "with drag" if drag else "no drag", **style))
    return Plot(tuple(layers), {"height": 260, "responsive": True, "show_grid": True,
                                "title": wrap_title(title, NARROW), "framewise": True,
                                "show_legend": False})


# the parameter map's frame
# the legend below the map, so that it covers no cell; dark, so that the white resonance
# lines show in it as on the map
MAP_OPTS = {"height": 420, "responsive": True, "xlim": tm.maps.FIG2_EPS_M,
            "ylim": tm.maps.FIG2_EPS_L,
            "legend_position": "bottom",
            "legend_opts": {"background_fill_color": "#404040", "background_fill_alpha": 1.0,
                            "label_text_color": "white"}}
MAP = (("eps_m", f"{EPS_M} = m₂/m₁ [-]"), EPS_L_AXIS)


# Fig. 2's one colour scale for every map (so that maps compare): log, 0.1-90 deg, values
# below drawn at its floor
MAP_CLIM = (0.1, 90.0)


def parameter_map(xs, ys, amax, model: str, title: str,
                  current: tuple[float, float] | None = None, tumbled=None,
                  j: int = 2) -> Plot:
    """Max |alpha_j| [deg] over (eps_m, eps_L) on the fixed log colour scale MAP_CLIM, the
    tumbled cells marked as a class of their own, the resonance curves of the Note's model
    where they fall in the frame, and the current point."""
    z = np.clip(np.asarray(amax, float), *MAP_CLIM)  # (NaN stays NaN: tumbled)
    # an Image (one bitmap: a marker's move repaints it at once, where 2500 quads took
    # the browser a noticeable time), on the regular grid of the map
    layers = [Layer(hv.Image, (np.asarray(xs, float), np.asarray(ys, float), z),
                    (*MAP, (f"max |alpha{j}|", f"max |{ALPHA[j]}| [deg]")),
                    style={"cmap": "viridis", "colorbar": True, "tools": ["hover"],
                           "logz": True, "clim": MAP_CLIM})]
    if model == "note":
        layers.extend(_resonance_curves())
    if tumbled is not None:  # (listed only when some cell tumbled)
        gx, gy = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float))
        t = np.asarray(tumbled, bool)
        layers.append(_xy(hv.Scatter, *_points(gx[t], gy[t]), MAP,
                          "tumbled (|alpha| > 90 deg)", color="#ff00ff", marker="square_x",
                          size=9))
    if current is not None:
        layers.append(_xy(hv.Scatter, [current[0]], [current[1]], MAP, "current",
                          color="red", size=16, marker="x", line_width=3))
    return Plot(tuple(layers), {"title": wrap_title(title, NARROW), **MAP_OPTS})


@functools.lru_cache(maxsize=1)
def _resonance_curves() -> tuple[Layer, ...]:
    """The resonance omega1 = 1 of the Note's model over the map's eps_m range, exact and
    to the Note's first order, each where it falls in the frame (built once: they depend on
    nothing)."""
    em = np.linspace(*tm.maps.FIG2_EPS_M, 50)
    lo, hi = MAP_OPTS["ylim"]
    out = []
    for order, label, style in (
            ("exact", "resonance ω₁ = n (exact, D14)", {"line_width": 2}),
            ("first", "resonance, Note's first order", {"line_dash": "dashed"})):
        y = np.array([resonance_eps_L(x, order=order) for x in em])
        inside = (y >= lo) & (y <= hi)
        if inside.any():  # only a line that is in the frame (and in the legend)
            out.append(_xy(hv.Curve, em, np.where(inside, y, np.nan), MAP, label,
                           color="white", **style))
    return tuple(out)


def density(h, rho, alts) -> Plot:
    """Density profile [kg/m^3] vs altitude [km] with the probes' perigee altitudes [m]."""
    prof = _xy(hv.Curve, rho, h, (("density", "ρ [kg/m³]"), ("altitude", "altitude [km]")),
               "density")
    marks = [Layer(hv.HLine, a / 1e3, style={"color": c, "line_dash": "dashed"})
             for a, c in zip(alts, ("#1f77b4", "#d62728"), strict=True)]
    return Plot((prof, *marks), {"logx": True, "height": 320, "responsive": True,
                                 "show_grid": True, "framewise": True,
                                 "title": "probe 1 (blue) and probe 2 (red) at perigee"})


def cell(text: str) -> str:
    """Text for a Markdown table cell: its bars (|alpha2|) are escaped, not column breaks."""
    return str(text).replace("|", "\\|")


def modes_table(rows) -> str:
    """Markdown table of :func:`app.compute.modes_rows`."""
    return ("| model | omega1 [n] | omega2 [n] | alpha2/alpha1 mode 1 | mode 2 |\n"
            "|---|---|---|---|---|\n"
            + "\n".join(f"| {r[0]} | {r[1]:.4f} | {r[2]:.4f} | {r[3]:.3f} | {r[4]:.2f} |"
                        for r in rows))


def drag_table(summary) -> str:
    """Markdown table of the steady pitch from :func:`app.compute.drag_summary`."""
    _, _, _, rows, ratios, H_local, budget = summary
    return ("Steady pitch on a circular orbit at this perigee "
            f"(local scale height {H_local / 1e3:.1f} km):\n\n"
            "| model | small-angle alpha1 | alpha2 | nonlinear alpha1 | alpha2 |\n"
            "|---|---|---|---|---|\n"
            + "\n".join(f"| {r[0]} | {r[1]:.2f} deg | {r[2]:.2f} deg | {r[3]:.2f} deg | "
                        f"{r[4]:.2f} deg |" for r in rows)
            + "\n\nRatio alpha2/alpha1: Note's printed formula "
            f"**{ratios['printed']:.3f}**, Note's model **{ratios['note']:.3f}**, "
            f"consistent physics **{ratios['consistent']:.3f}**."
            + ("\n\n" + budget_table(budget) if budget is not None else ""))


def budget_table(b) -> str:
    """Markdown table of the orbiter's drag budget (:func:`tethermodel.drag_budget`)."""
    return ("The orbiter's drag budget (consistent model, steady pitch, circular orbit):\n\n"
            "| drag on tether [N] | on probes [N] | total [N] | delta-v [m/s per day] | "
            "propellant at Isp 300 s [kg per day] | uncompensated decay [km per day] | "
            "days until the lower probe is at 90 km |\n|---|---|---|---|---|---|---|\n"
            f"| {b.force_tether:.2f} | {b.force_probes:.2f} | {b.force:.2f} | "
            f"{b.delta_v_per_day:.2f} | {b.propellant_per_day:.0f} | {b.decay_per_day:.1f} | "
            f"{b.days_to_floor:.2f} |")


def feasibility_table(f) -> str:
    """Markdown table of an altitude sweep (:func:`tethermodel.feasibility`)."""
    def fmt(x):
        return "-" if x != x else f"{x:.1f}"

    rows = "\n".join(
        f"| {r.probe_altitude:.0f} | {fmt(r.alpha1_steady)} / {fmt(r.alpha2_steady)} | "
        f"{fmt(r.peak1)} / {fmt(r.peak2)} | {fmt(r.altitude2[1])} - {fmt(r.altitude2[2])} | "
        f"{fmt(r.tension1[0])} - {fmt(r.tension1[1])} | {fmt(r.tension2[0])} - "
        f"{fmt(r.tension2[1])} | {'pass' if r.passed else 'fail: ' + cell(r.reason)} |"
        for r in f.rows)
    lowest = "none" if f.lowest != f.lowest else f"{f.lowest:.0f} km"
    return (f"Criterion: {f.criterion}. Lowest passing altitude of the lower probe: "
            f"**{lowest}**.\n\n| lower probe [km] | steady alpha1 / alpha2 [deg] | peak "
            "alpha1 / alpha2 [deg] | lower probe min - max [km] | T1 min - max [N] | "
            "T2 min - max [N] | verdict |\n|---|---|---|---|---|---|---|\n" + rows)


def uncertainty_table(s, mc) -> str:
    """Markdown tables of the steady pitch's sensitivities (:func:`tethermodel.uncertainty.
    sensitivities`) and a Monte Carlo's envelopes (:func:`~tethermodel.uncertainty.
    monte_carlo`)."""
    from tethermodel.uncertainty import METRICS

    def fmt(x):
        return "-" if x != x else f"{x:.3g}"

    names = {"density": "density", "cd_tether": "C_D tether", "cd_probe": "C_D probes",
             "tether_diameter": "tether diameter", "scale_height": "scale height H (density "
             "at the lower probe fixed)"}
    sens = "\n".join(f"| {label} | {fmt(getattr(s, k)[0])} | {fmt(getattr(s, k)[1])} |"
                      for k, label in names.items())
    env = "\n".join(f"| {cell(what)} | {unit} | "
                     + " | ".join(fmt(x) for x in mc.envelope(name)) + " |"
                     for name, (unit, what) in METRICS.items())
    return (f"Sensitivities of the steady pitch (alpha1 = {s.alpha1:.2f} deg, alpha2 = "
            f"{s.alpha2:.2f} deg, {s.model} model): d alpha / d ln x, so that a 10% rise of x "
            "moves alpha by a tenth of the number.\n\n| x | d alpha1 / d ln x [deg] | "
            "d alpha2 / d ln x [deg] |\n|---|---|---|\n" + sens
            + f"\n\nMonte Carlo of {mc.samples} runs (density, drag coefficients and tether "
            "diameter log-normal, release angles and rates normal; "
            f"{cell(mc.criterion)}): **{mc.pass_fraction:.0%} pass**.\n\n| quantity | unit | "
            "5% | 50% | 95% |\n|---|---|---|---|---|\n" + env)


def series(x, ys: dict, xlabel, ylabel, title: str = "") -> Plot:
    """Curves ys {label: (y, colour)} over x."""
    layers = tuple(_xy(hv.Curve, x, y, (xlabel, ylabel), name, color=color)
                   for name, (y, color) in ys.items())
    return Plot(layers, {"height": 220, "responsive": True, "legend_position": "right",
                         "show_grid": True, "framewise": True,
                         "title": wrap_title(title, WIDE)})


def chain(across: np.ndarray, radial: np.ndarray, probes, xlabel) -> Plot:
    """The lumped chain at one instant: radial [km] against an offset [m] (along-track or
    cross-track), the probes marked; the axes are not to the same scale (a 100 km tether
    swings by metres to kilometres)."""
    dims = (xlabel, ("radial", "radial from the orbiter [km]"))
    layers = (_xy(hv.Curve, across, radial, dims, "tether", color="#555555"),
              _xy(hv.Scatter, across[list(probes)], radial[list(probes)], dims, "probes",
                  color="#d62728", size=8))
    span = max(float(np.max(np.abs(across))), 1.0) * 1.2
    return Plot(layers, {"height": 320, "width": 260, "show_grid": True,
                         "xlim": (-span, span), "show_legend": False,
                         "ylim": (float(np.min(radial)) * 1.05, 2.0)})


def ladder(omega, kind, rigid) -> Plot:
    """The lumped chain's frequencies by mode number, coloured by kind, with the rigid exact
    omega1, omega2 as lines (what the rigid models keep)."""
    n = np.arange(1, len(omega) + 1)
    dims = (("mode", "mode number [-]"), OMEGA)
    layers = [_xy(hv.Scatter, *_points(n[kind == k], omega[kind == k]), dims, k,
                  color=c, size=6) for k, c in KIND_COLORS.items()]
    layers += [Layer(hv.HLine, float(w), style={"color": COLORS["exact"],
                                                 "line_dash": "dashed"}) for w in rigid]
    return Plot(tuple(layers), {"logy": True, "height": 300, "responsive": True,
                                "show_grid": True, "legend_position": "right",
                                "framewise": True, "yticks": OMEGA_TICKS + [50, 100, 1e3, 1e4,
                                                                           1e5],
                                "title": "lumped tether modes (dashed: rigid exact model)"})


COMPUTING = "(computing)"  # a table's value still to come


def lumped_table(r, mission, modes, steady, resolution=None) -> str:
    """Markdown summary of a lumped run: the steady drag state with its resolution
    estimates (:class:`tethermodel.lumped.SteadyFigures`), the run's envelope peaks and
    largest samples, tensions and stretch (:func:`tethermodel.lumped.run_figures` for
    ``mission``) with theirs when ``resolution`` gives them (in that order), slack, the
    slowest modes of each kind. None for the run ``r``, ``steady`` or ``resolution``: still
    to be computed (the table says so)."""
    def kinds(k: str) -> str:
        return ", ".join(f"{w:.3g}" for w in modes.omega[modes.kind == k][:3])

    scale = np.array([DEG] * 10 + [1.0] * 3)  # [rad] -> [deg]; [N], [m] as they are
    f = None if r is None else tm.lumped.run_figures(r, mission) * scale
    res = None if resolution is None else np.asarray(resolution) * scale

    def pm(i: int, fmt: str) -> str:
        if f is None:
            return COMPUTING
        if res is None:
            return f"{f[i]:{fmt}} ± {COMPUTING}"
        return f"{f[i]:{fmt}} ± " + ("?" if not np.isfinite(res[i]) else f"{res[i]:{fmt}}")

    if steady is None:
        pitch = bow = COMPUTING
    else:
        dr = np.degrees(steady.resolution)
        pitch = (f"{np.degrees(steady.alpha1):.3f} ± {dr[0]:.3f}, "
                 f"{np.degrees(steady.alpha2):.3f} ± {dr[1]:.3f}")
        bow = f"{np.degrees(steady.bow):.2f} ± {dr[2]:.2f}"
    beads = "" if steady is None else f" ({steady.beads} beads)"
    rows = [(f"steady drag pitch alpha1, alpha2, circular orbit [deg]{beads}", pitch),
            ("steady bow at probe 1 (tangent against chord) [deg]", bow),
            ("peak |alpha1|, |alpha2| of the run: orbital band's peak + fast amplitude [deg]",
             f"{pm(0, '.3f')}, {pm(1, '.3f')}"),
            ("peak roll |beta1|, |beta2|: orbital band's peak + fast amplitude [deg]",
             f"{pm(2, '.3f')}, {pm(3, '.3f')}"),
            ("bow at probe 1: orbital band's peak + fast amplitude [deg]", pm(4, ".2f")),
            ("largest sample of |alpha1|, |alpha2| (the fast modes' phases decide it) [deg]",
             f"{pm(5, '.3f')}, {pm(6, '.3f')}"),
            ("largest sample of |beta1|, |beta2| [deg]", f"{pm(7, '.3f')}, {pm(8, '.3f')}"),
            ("largest sample of the bow at probe 1 [deg]", pm(9, ".2f")),
            ("top tension, min / max [N]", f"{pm(10, '.1f')} / {pm(11, '.1f')}"),
            ("static stretch now [m]", pm(12, ".1f")),
            ("slack segment", COMPUTING if r is None else "yes" if r.slack else "no"),
            ("pendulum modes [n]", kinds("pendulum")), ("roll modes [n]", kinds("roll")),
            ("string modes [n]", kinds("string")), ("axial (bounce) modes [n]", kinds("axial"))]
    return ("| lumped tether (± a resolution estimate: the larger change at half and at twice "
            "the beads) | value |\n|---|---|\n"
            + "\n".join(f"| {cell(a)} | {cell(b)} |" for a, b in rows))


def mission_card(rows) -> str:
    """Markdown of the mission card's (label, value, unit) rows."""
    return ("| mission (SI) | value | unit |\n|---|---|---|\n"
            + "\n".join(f"| {cell(a)} | {cell(b)} | {cell(c)} |" for a, b, c in rows))


# the Design tab: a design's verdict (feasible, or the requirement that binds it) as a
# colour, and each design dimension's axis (value scale to the axis' unit, label)
VERDICTS = {"feasible": "#2ca02c", "target_altitude": "#1f77b4", "min_separation": "#9467bd",
            "max_pitch_deg": "#ff7f0e", "min_tension_fraction": "#8c564b",
            "max_delta_v": "#e377c2", "max_tether_mass": "#7f7f7f", "tumbled": "#d62728",
            "no drag equilibrium": "#000000"}
DESIGN_DIMS = {"eps_m": (1.0, ("eps_m", f"{EPS_M} = m₂/m₁ [-]")),
               "eps_L": (1.0, EPS_L_AXIS),
               "probe_altitude": (1e-3, ("probe_altitude", "lower probe perigee altitude "
                                                           "(hanging) [km]"))}


def design_region(x, y, verdict, axes: tuple[str, str], boundary, recommended,
                  title: str, bisections: int) -> Plot:
    """A design map over two design dimensions ``axes`` (SI values x, y of each cell and
    its ``verdict``: "feasible" or the requirement that binds it): one square marker per
    design coloured by its verdict, the boundary points (x, y) after ``bisections``
    bisections and the recommended design."""
    (sx, dx), (sy, dy) = DESIGN_DIMS[axes[0]], DESIGN_DIMS[axes[1]]
    x, y, verdict = np.asarray(x, float) * sx, np.asarray(y, float) * sy, np.asarray(verdict)
    dims = (dx, dy)
    layers = [_xy(hv.Scatter, *_points(x[verdict == v], y[verdict == v]), dims,
                  "feasible" if v == "feasible" else f"fails {v}", color=c, marker="square",
                  size=14, fill_alpha=0.85) for v, c in VERDICTS.items()]
    bx, by = (np.asarray(b, float) * s for b, s in zip(boundary, (sx, sy), strict=True))
    layers.append(_xy(hv.Scatter, *_points(bx, by), dims,
                      f"boundary, bisected {bisections}x" if bisections else "boundary",
                      color="#000000", marker="x", size=8, line_width=2))
    rx, ry = ([recommended[0] * sx], [recommended[1] * sy]) if recommended else ([], [])
    layers.append(_xy(hv.Scatter, *_points(rx, ry), dims, "recommended", color="#e31a1c",
                      marker="star", size=22))
    return Plot(tuple(layers), {"height": 420, "responsive": True, "legend_position": "right",
                                "show_grid": True, "framewise": True,
                                "title": wrap_title(title, WIDE)})


def design_front(altitude, delta_v, feasible, front, recommended, title: str) -> Plot:
    """The feasible designs' steady altitude [km] against the orbiter's delta-v [m/s per
    day], the Pareto front among them, and the recommended design."""
    a, v = np.asarray(altitude, float), np.asarray(delta_v, float)
    f, p = np.asarray(feasible, bool), np.asarray(front, bool)
    dims = (("altitude", "lower probe's steady perigee altitude [km]"),
            ("delta_v", "orbiter's make-up Δv [m/s per day]"))
    rx, ry = ([recommended[0]], [recommended[1]]) if recommended else ([], [])
    layers = (_xy(hv.Scatter, *_points(a[f & ~p], v[f & ~p]), dims, "feasible",
                  color="#bbbbbb", size=7),
              _xy(hv.Scatter, *_points(a[p], v[p]), dims, "Pareto front", color="#1f77b4",
                  size=9),
              _xy(hv.Scatter, *_points(rx, ry), dims, "recommended", color="#e31a1c",
                  marker="star", size=22))
    return Plot(layers, {"height": 320, "responsive": True, "legend_position": "right",
                         "show_grid": True, "framewise": True,
                         "title": wrap_title(title, WIDE)})


def design_table(recommended: dict, requirements: dict, feasible: int, designs: int,
                 checks: dict | None = None) -> str:
    """Markdown: the requirements in words, how many designs meet them, the recommended
    design with its margin to each requirement (and, with ``checks``, each requirement's
    margin by the scipy reference and the lumped tether with its resolution)."""
    lines = [f"**{feasible} of {designs} designs meet every requirement:**", ""]
    lines += [f"- {cell(text)}" for text in requirements.values()]
    if not recommended:
        return "\n".join([*lines, "", "No design of the space meets them all."])
    out = recommended["outputs"]
    lines += ["", f"**Recommended** (the largest least margin; binding: "
                  f"{cell(recommended['binding'])}): {EPS_M} = {recommended['eps_m']:.4g}, "
                  f"{EPS_L} = {recommended['eps_L']:.4g}, lower probe "
                  f"{recommended['probe_altitude']:.4g} km hanging, "
                  f"{out['altitude']:.2f} km steady; steady pitch "
                  f"{out['alpha1_steady']:.2f}, {out['alpha2_steady']:.2f} deg; peaks "
                  f"{out['peak1']:.2f}, {out['peak2']:.2f} deg; Δv {out['delta_v']:.3g} m/s "
                  "per day.", ""]
    header = "| requirement | limit | margin |"
    rule = "|---|---|---|"
    ref = (checks or {}).get("reference", {}).get("margins")
    lumped = (checks or {}).get("lumped", {})
    if ref is not None:
        header += " margin, scipy reference |"
        rule += "---|"
    if lumped.get("margins"):
        header += " margin, lumped tether (± resolution) |"
        rule += "---|"
    lines += [header, rule]
    errors = {"target_altitude": "altitude", "min_separation": "separation",
              "max_pitch_deg": "peak", "min_tension_fraction": "tension_fraction"}
    for name, m in recommended["margins"].items():
        row = f"| {name} | {m['limit']:g} {m['unit']} | {m['margin']:.3g} |"
        if ref is not None:
            row += f" {ref[name]:.3g} |"
        if lumped.get("margins"):
            res = lumped["resolution"]
            key = errors.get(name, "")
            err = (max(res["peak1"], res["peak2"]) if key == "peak" else res.get(key))
            value = lumped["margins"].get(name)
            row += (" not evaluated |" if value is None else
                    f" {value:.3g}" + (f" ± {err:.2g} |" if err is not None else " |"))
        lines.append(row)
    if lumped.get("margins"):
        rigid = lumped["rigid_span"]
        lines += ["", f"The lumped tether's peaks and tensions are over {lumped['orbits']} "
                      f"orbits at e = {lumped['e']:g} (the rigid model over the same span: "
                      f"peaks {rigid['peak1']:.2f}, {rigid['peak2']:.2f} deg, tension "
                      f"fraction {rigid['tension_fraction']:.3f})."]
    elif lumped.get("error"):
        lines += ["", f"Lumped tether: {cell(lumped['error'])}"]
    return "\n".join(lines)
