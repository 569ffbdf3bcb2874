"""Plots redrawn in place.

A :class:`LivePlot` draws a :class:`app.plots.Plot` (curves, scatters, a mesh and lines as
plain arrays) as a Bokeh figure once (:func:`draw`). A redraw takes the new plot and, when
it has the same layers as the drawn one, only writes their arrays into the figure's
existing glyph sources (and moves the lines): no new or moved Bokeh models, so the browser
gets the new columns and repaints. A plot with other layers is drawn afresh, in the thread
that computed it where it can (:meth:`LivePlot.drawn`): the event loop only attaches the
figure. Axes without
fixed limits are fitted to the new data with HoloViews' padding (as its ``framewise``
option does).

The figures are drawn with Bokeh directly, in HoloViews' look, for the dashboard and for
every file (the exported figures, the report and its PDF: :func:`app.report.layout`), so
that a file shows what the reviewer saw. Measured (docs/dashboard.md,
docs/performance.md): HoloViews' update of an overlay and Bokeh's recompute of the model
graph it caused took about two thirds of the server's time per slider release, and
HoloViews' first render of a figure 70-95 ms against about 20 ms.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import holoviews as hv
import numpy as np
import panel as pn
from bokeh.models import (
    ColorBar,
    ColumnDataSource,
    Div,
    FixedTicker,
    HoverTool,
    Legend,
    LegendItem,
    LinearColorMapper,
    LogColorMapper,
    Range1d,
    Span,
)
from bokeh.palettes import Viridis256
from bokeh.plotting import figure as bokeh_figure
from holoviews.core.util import compute_edges, dimension_sanitizer, range_pad

from .plots import MESHES, Layer, Plot
from .work import attempt

LINES = (hv.VLine, hv.HLine)


def _name(dim) -> str:
    """A dimension's name (its data column): ``dim``, or the name of a (name, label)."""
    return dim[0] if isinstance(dim, tuple) else dim


def _label(dim) -> str:
    """A dimension's label (its axis title): ``dim``, or the label of a (name, label)."""
    return dim[1] if isinstance(dim, tuple) else dim


def signature(plot: Plot) -> tuple:
    """What a push keeps: each layer's type, dimensions, label, style (and a mesh's grid),
    and the frame options but the title and the values of fixed axis limits (a push sets
    them: titles carry the parameters, and panels that share an axis share new limits;
    whether an axis is fixed is kept)."""
    frame = sorted((k, v is not None) if k in ("xlim", "ylim") else (k, v)
                   for k, v in plot.opts.items() if k != "title")
    return (tuple((layer.kind.__name__, layer.dims, layer.label, repr(sorted(layer.style.items())),
                   _grid(layer)) for layer in plot.layers), repr(frame))


def _grid(layer: Layer) -> bytes:
    """A QuadMesh's cell coordinates (a push replaces only its values), else b'' (an Image's
    push moves its frame too)."""
    if layer.kind is not hv.QuadMesh:
        return b""
    return b"".join(np.asarray(v, float).tobytes() for v in layer.data[:2])


def _same(old, new) -> bool:
    return np.array_equal(np.asarray(old), np.asarray(new), equal_nan=True)


def _image_columns(layer: Layer) -> dict:
    """An Image's columns (HoloViews' names): the bitmap of z (rows of y, from the bottom)
    and its frame, the grid's cells each centred on its point."""
    xs, ys, z = (np.asarray(v, float) for v in layer.data)
    dx, dy = (xs[-1] - xs[0]) / (xs.size - 1), (ys[-1] - ys[0]) / (ys.size - 1)
    return {"x": [xs[0] - dx / 2], "y": [ys[0] - dy / 2], "dw": [dx * xs.size],
            "dh": [dy * ys.size], "image": [z]}


def _mesh_columns(layer: Layer) -> dict:
    """A QuadMesh's columns for one ``Quad`` per cell, x-major (HoloViews' cell order and
    column names: the edges, the value, the cell centres)."""
    xs, ys, z = (np.asarray(v, float) for v in layer.data)
    xe, ye = compute_edges(xs), compute_edges(ys)  # midpoints, as HoloViews infers them
    nx, ny = xs.size, ys.size
    kx, ky, kz = (dimension_sanitizer(_name(d)) for d in layer.dims[:3])
    return {"left": np.repeat(xe[:-1], ny), "right": np.repeat(xe[1:], ny),
            kz: z.T.flatten(), "bottom": np.tile(ye[:-1], nx), "top": np.tile(ye[1:], nx),
            kx: np.repeat(xs, ny), ky: np.tile(ys, nx)}


def _columns_pusher(source):
    """A push of a Curve or Scatter layer's (x, y) into ``source``: the columns that did
    not change are not sent."""
    x, y = list(source.data)

    def push(new: Layer):
        cols = dict(zip((x, y), new.data, strict=True))
        changed = {k: v for k, v in cols.items() if not _same(source.data[k], v)}
        if len(changed) == 2 or any(len(v) != len(source.data[x]) for v in changed.values()):
            source.data = cols
        elif changed:  # one column: only it is sent
            source.data.update(changed)
    return push


def _mesh_pusher(source, mapper, z: str):
    """A push of a QuadMesh's values (its grid is part of the :func:`signature`) and of
    its colour mapper's range (framewise: the finite values' extent; ``mapper`` None for a
    fixed range)."""
    def push(new: Layer):
        values = np.asarray(new.data[2], float).T.flatten()
        if not _same(source.data[z], values):
            source.data[z] = values
        if mapper is not None:
            _scale(mapper, values)
    return push


def _scale(mapper, values) -> None:
    finite = values[np.isfinite(values)]
    if finite.size:
        mapper.update(low=finite.min(), high=finite.max())


def _extent(values, log: bool) -> tuple[float, float]:
    """Finite (for a log axis: positive) minimum and maximum of ``values``, or NaNs."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)] if log else v[np.isfinite(v)]
    return (v.min(), v.max()) if v.size else (np.nan, np.nan)


def _fit(axes, pads, layers) -> None:
    """Set each free axis to the union of the layers' extents, each padded by its own
    padding, as HoloViews' ``framewise`` does; a line (VLine, HLine) counts on its own
    axis."""
    for rng, axis, log in axes:
        ends = []
        for layer, pad in zip(layers, pads, strict=True):
            if layer.kind in LINES:
                if (axis == 0) == (layer.kind is hv.VLine):
                    ends.append(_extent([layer.data], log))
            elif layer.kind in MESHES and not np.isfinite(layer.data[2]).any():
                continue  # (cells that show nothing)
            else:
                lo, hi = _extent(layer.data[axis], log)
                ends.append(range_pad(lo, hi, pad[axis], log) if lo < hi and pad[axis] else
                            (lo, hi))
        ends = [e for e in ends if np.isfinite(e).all()]
        if not ends:
            continue  # nothing to fit: keep the range
        lo, hi = min(e[0] for e in ends), max(e[1] for e in ends)
        if lo == hi:  # one value: a span of one decade (log) or of 2 around it
            lo, hi = (lo / 10, hi * 10) if log else (lo - 1, hi + 1)
        rng.start, rng.end = lo, hi


def text_div(text: str = "", **styles) -> Div:
    """A Bokeh ``Div`` that shows ``text`` as text (``render_as_text``: the browser sets
    ``textContent``, so no value can become markup, a script or a link)."""
    return Div(text=text, render_as_text=True,
               styles={"white-space": "pre-wrap", **styles})


# HoloViews' defaults (the look the dashboard had when HoloViews drew it)
PADDING = {"Curve": (0.0, 0.1), "Scatter": (0.1, 0.1), "QuadMesh": (0.0, 0.0),
           "Image": (0.0, 0.0)}  # per side
CYCLE = "#30a2da"  # the colour of a layer that names none
TOOLS = "pan,wheel_zoom,box_zoom,save,reset"
FONTS = {"title": "13px", "label": "13px", "ticks": "11px"}


@dataclass(frozen=True, eq=False)
class Drawing:
    """A plot drawn as a Bokeh figure, with what a push into it needs (see :func:`draw`):
    one push per layer, and the free axes as (range, axis index, log) with each layer's
    padding per side on (x, y)."""

    figure: object
    pushes: list
    signature: tuple
    axes: list
    pads: list


def draw(plot: Plot) -> Drawing:
    """Draw ``plot`` as a new Bokeh figure, with HoloViews' look (its tools, fonts, padding,
    legend and colour bar placement); the one drawing of a plot, in the dashboard and in
    every file (``tests/test_app_state.py`` holds a pushed redraw to a fresh one). Bokeh
    directly, not HoloViews: rendering the figures of a tab through HoloViews took
    70-95 ms per figure on the server's one event loop against about 20 ms, and opening ten
    sessions at once queued every release behind them (docs/performance.md)."""
    o = plot.opts
    limits = [o.get("xlim"), o.get("ylim")]
    logs = [bool(o.get("logx")), bool(o.get("logy"))]
    dims = next((layer.dims for layer in plot.layers if layer.dims), ("", ""))
    responsive = bool(o.get("responsive"))
    # data_aspect: the sizes are the frame's (HoloViews' meaning), so that equal data
    # spans are equal lengths on screen
    size = ({"frame_height": o.get("height", 300), "frame_width": o.get("width", 300)}
            if o.get("data_aspect") else
            {"height": o.get("height", 300), "width": o.get("width", 300)})
    fig = bokeh_figure(
        title=o.get("title", ""), **size,
        sizing_mode="stretch_width" if responsive else "fixed", tools=TOOLS,
        toolbar_location="right", output_backend="canvas", min_border=10,
        x_axis_type="log" if logs[0] else "linear", y_axis_type="log" if logs[1] else "linear",
        x_range=Range1d(*(limits[0] or (0, 1))), y_range=Range1d(*(limits[1] or (0, 1))),
        x_axis_label=_label(dims[0]), y_axis_label=_label(dims[1]))
    fig.title.text_font_size = FONTS["title"]
    for axis in (*fig.xaxis, *fig.yaxis):
        axis.axis_label_text_font_size = FONTS["label"]
        axis.major_label_text_font_size = FONTS["ticks"]
    for grid in fig.grid:
        grid.grid_line_color = "#e5e5e5" if o.get("show_grid") else None
    for axis, ticks in ((fig.xaxis, o.get("xticks")), (fig.yaxis, o.get("yticks"))):
        if ticks:
            axis.ticker = FixedTicker(ticks=list(ticks))
    pushes, items = [], []
    for layer in plot.layers:
        push, renderer = _layer(fig, layer)
        if layer.label and layer.kind not in MESHES:
            item = LegendItem(label=layer.label, renderers=[renderer], visible=layer.listed)
            items.append(item)
            push = _listed(push, item)
        pushes.append(push)
    if items and o.get("show_legend", True):
        _legend(fig, items, o.get("legend_position"), o.get("legend_opts", {}))
    axes = [(rng, axis, log) for axis, (rng, lim, log) in
            enumerate(zip((fig.x_range, fig.y_range), limits, logs, strict=True)) if lim is None]
    pads = [PADDING.get(layer.kind.__name__, (0.0, 0.0)) for layer in plot.layers]
    _fit(axes, pads, plot.layers)
    return Drawing(fig, pushes, signature(plot), axes, pads)


def _listed(push, item):
    """``push`` that also lists the layer in the legend only while it draws something."""
    def listed(new: Layer):
        push(new)
        if item.visible != new.listed:
            item.visible = new.listed
    return listed


def _layer(fig, layer: Layer):
    """Draw ``layer`` into ``fig``: (its push, its renderer)."""
    s = dict(layer.style)
    color = s.get("color", CYCLE)
    if layer.kind in LINES:
        span = Span(location=layer.data, line_color=color, line_width=s.get("line_width", 3),
                    line_alpha=s.get("alpha", 1.0), line_dash=s.get("line_dash", "solid"),
                    dimension="height" if layer.kind is hv.VLine else "width")
        fig.renderers.append(span)  # drawn in layer order (as HoloViews does)
        return (lambda new: setattr(span, "location", new.data)), span
    if layer.kind is hv.QuadMesh:
        return _mesh(fig, layer, s)
    if layer.kind is hv.Image:
        return _image(fig, layer, s)
    if layer.kind not in (hv.Curve, hv.Scatter):
        raise ValueError(f"cannot draw a {layer.kind.__name__} layer")
    x, y = (_name(d) for d in layer.dims[:2])
    source = ColumnDataSource(dict(zip((x, y), layer.data, strict=True)))
    if layer.kind is hv.Curve:
        renderer = fig.line(x, y, source=source, line_color=color,
                            line_width=s.get("line_width", 2),
                            line_dash=s.get("line_dash", "solid"))
    else:
        renderer = fig.scatter(x, y, source=source, marker=s.get("marker", "circle"),
                               size=s.get("size", 5), line_color=color, fill_color=color,
                               fill_alpha=s.get("fill_alpha", 1.0),
                               line_width=s.get("line_width", 1))
    _quiet(renderer)
    return _columns_pusher(source), renderer


def _mesh(fig, layer: Layer, s: dict):
    """A QuadMesh as one ``Quad`` per cell coloured by a framewise colour mapper, with a
    colour bar and a hover tool when its style asks for them."""
    cols = _mesh_columns(layer)
    z = dimension_sanitizer(_name(layer.dims[2]))
    mapper, fixed = _mapper(cols[z], s)
    source = ColumnDataSource(cols)
    renderer = fig.quad(left="left", right="right", bottom="bottom", top="top",
                        source=source, fill_color={"field": z, "transform": mapper},
                        line_alpha=0)
    _quiet(renderer)
    if s.get("colorbar"):
        fig.add_layout(ColorBar(color_mapper=mapper, title=_label(layer.dims[2])), "right")
    if "hover" in s.get("tools", ()):
        kx, ky = (dimension_sanitizer(_name(d)) for d in layer.dims[:2])
        fig.add_tools(HoverTool(renderers=[renderer], tooltips=[
            (_label(layer.dims[0]), f"@{{{kx}}}"), (_label(layer.dims[1]), f"@{{{ky}}}"),
            (_label(layer.dims[2]), f"@{{{z}}}")]))
    return _mesh_pusher(source, None if fixed else mapper, z), renderer


def _mapper(values, s: dict):
    """The colour mapper of a mesh's ``values`` (its style: logz, clim, cmap) and whether
    its range is fixed."""
    kind = LogColorMapper if s.get("logz") else LinearColorMapper
    mapper = kind(palette=Viridis256 if s.get("cmap", "viridis") == "viridis" else s["cmap"],
                  nan_color="rgba(0, 0, 0, 0)")
    fixed = s.get("clim")
    if fixed:  # one colour scale for every redraw (HoloViews' clim)
        mapper.update(low=fixed[0], high=fixed[1])
    else:
        _scale(mapper, np.asarray(values, float).ravel())
    return mapper, bool(fixed)


def _image(fig, layer: Layer, s: dict):
    """An Image as one bitmap coloured by its colour mapper, with a colour bar and a hover
    tool when its style asks for them (as HoloViews draws it)."""
    cols = _image_columns(layer)
    mapper, fixed = _mapper(cols["image"][0], s)
    source = ColumnDataSource(cols)
    renderer = fig.image(image="image", x="x", y="y", dw="dw", dh="dh", source=source,
                         color_mapper=mapper)
    if s.get("colorbar"):
        fig.add_layout(ColorBar(color_mapper=mapper, title=_label(layer.dims[2])), "right")
    if "hover" in s.get("tools", ()):
        fig.add_tools(HoverTool(renderers=[renderer], tooltips=[
            (_label(layer.dims[0]), "$x"), (_label(layer.dims[1]), "$y"),
            (_label(layer.dims[2]), "@image")]))

    def push(new: Layer):
        cols = _image_columns(new)
        frame = {k: v for k, v in cols.items() if k != "image" and source.data[k] != v}
        z = cols["image"][0]
        if not _same(source.data["image"][0], z):
            frame["image"] = [z]
        if frame:
            source.data.update(frame)
        if not fixed:
            _scale(mapper, z.ravel())
    return push, renderer


def _quiet(renderer) -> None:
    """HoloViews' unselected and muted glyphs (alpha 0.1 and 0.2)."""
    renderer.nonselection_glyph = renderer.glyph.clone(line_alpha=0.1)
    renderer.muted_glyph = renderer.glyph.clone(line_alpha=0.2)
    if hasattr(renderer.glyph, "fill_alpha"):
        renderer.nonselection_glyph.fill_alpha = 0.1
        renderer.muted_glyph.fill_alpha = 0.2


def _legend(fig, items: list, position: str | None, opts: dict) -> None:
    """One legend (click mutes a layer): right of the frame, below it (horizontal) or in
    its top right corner."""
    legend = Legend(items=items, click_policy="mute", label_text_font_size=FONTS["label"],
                    border_line_alpha=0.5, background_fill_alpha=0.95)
    if position == "right":
        legend.location = (0, 0)
        fig.add_layout(legend, "right")
    elif position == "bottom":
        legend.update(location=(0, 0), orientation="horizontal")
        fig.add_layout(legend, "below")
    else:
        legend.location = "top_right"
        fig.add_layout(legend, "center")
    legend.update(**opts)


KEEP = object()  # what a plot function returns to keep the drawn plot as it is (a stage
# that leaves it to a later one)


class LivePlot:
    """``plot()`` drawn in a Bokeh pane (empty until the first :meth:`show`); :meth:`show`
    draws a new plot in place (see the module docstring). :meth:`compute` may run in any
    thread (it builds plain arrays); :meth:`show` runs on the session's document."""

    def __init__(self, plot: Callable[[], Plot], sizing_mode: str = "stretch_width"):
        self._plot = plot
        self.pane = pn.pane.Bokeh(sizing_mode=sizing_mode)
        self._drawing: Drawing | None = None

    def _pushes(self, plot: Plot) -> bool:
        """Whether ``plot`` can be pushed into the drawn figure."""
        d = self._drawing
        return d is not None and signature(plot) == d.signature

    def current(self) -> Plot:
        """The current ``plot()`` (an exception it raises is raised)."""
        return self._plot()

    def compute(self) -> Plot | Exception:
        """The current ``plot()`` (or :data:`KEEP`), or the exception it raised."""
        return attempt(self._plot)

    def drawn(self, plot, theme=None) -> Drawing | None:
        """The figure :meth:`show` would draw afresh for ``plot`` (a :meth:`compute`
        result), drawn now, each of its models themed with ``theme`` (a Bokeh theme: the
        document's, which the pane and the document apply again as it attaches, a no-op on
        a model that holds that theme's values); None if it would push into the drawn one.
        A stage calls this in its worker thread, so that building a figure's Bokeh models
        (25-35 ms each; a tab's first paint draws 3-6) and theming them are not the work of
        the event loop that serves every session."""
        if not self.attaches(plot) or isinstance(plot, Exception):
            return None

        def themed() -> Drawing:
            drawing = draw(plot)
            if theme is not None:
                for model in drawing.figure.references():
                    theme.apply_to_model(model)
            return drawing

        drawing = attempt(themed)
        return None if isinstance(drawing, Exception) else drawing

    def attaches(self, plot) -> bool:
        """Whether :meth:`show` of ``plot`` attaches new Bokeh models (a figure drawn afresh,
        a message in its place) rather than pushing into the drawn ones."""
        return plot is not KEEP and (isinstance(plot, Exception) or not self._pushes(plot))

    def show(self, plot: Plot | Exception, drawn: Drawing | None = None) -> None:
        """Draw ``plot``: push its arrays, or render it when its layers differ from the
        drawn ones (as ``drawn``, if given: :meth:`drawn`'s figure for it). An exception is
        shown as text instead of the plot (the next plot is rendered afresh). :data:`KEEP`
        keeps the drawn plot."""
        if plot is KEEP:
            return
        if isinstance(plot, Exception):
            self._drawing = None
            self.pane.object = text_div(f"Could not compute this plot: {plot}")
            return
        if not self._pushes(plot):
            self._drawing = drawn or draw(plot)
            self.pane.object = self._drawing.figure
            return
        for push, layer in zip(self._drawing.pushes, plot.layers, strict=True):
            push(layer)
        fig = self._drawing.figure
        if fig.title.text != plot.opts.get("title", ""):
            fig.title.text = plot.opts.get("title", "")
        for rng, lim in ((fig.x_range, plot.opts.get("xlim")),
                         (fig.y_range, plot.opts.get("ylim"))):
            if lim is not None and (rng.start, rng.end) != tuple(lim):
                rng.start, rng.end = lim
        _fit(self._drawing.axes, self._drawing.pads, plot.layers)

    def redraw(self) -> None:
        """Compute and draw the current ``plot()`` in the calling thread."""
        self.show(self.compute())


class LiveText:
    """Markdown of numbers from ``text()`` (tables built by :mod:`app.plots`, no user
    input), with :meth:`compute` and :meth:`show` as :class:`LivePlot` (empty until the
    first :meth:`show`). A failure is shown
    as plain text in place of the Markdown."""

    def __init__(self, text: Callable[[], str]):
        self._text = text
        self._markdown = pn.pane.Markdown(sizing_mode="stretch_width")
        self._error = text_div()
        self.pane = pn.Column(self._markdown, pn.pane.Bokeh(self._error, visible=False),
                              sizing_mode="stretch_width")

    def compute(self) -> str | Exception:
        """The current ``text()``, or the exception it raised."""
        return attempt(self._text)

    def drawn(self, text, theme=None) -> None:
        """None: nothing to draw beforehand (:meth:`LivePlot.drawn`)."""
        return None

    def attaches(self, text) -> bool:
        """Whether :meth:`show` attaches new Bokeh models: never (the Markdown and the
        message are changed in place)."""
        return False

    def show(self, text: str | Exception, drawn: None = None) -> None:
        """Show the Markdown ``text``, or an exception as plain text (:data:`KEEP`: keep
        what is shown); ``drawn`` as :meth:`LivePlot.show`'s (always None here)."""
        if text is KEEP:
            return
        failed = isinstance(text, Exception)
        if failed:
            self._error.text = f"Could not compute this view: {text}"
        elif text != self._markdown.object:
            self._markdown.object = text
        self._markdown.visible, self.pane[1].visible = not failed, failed
