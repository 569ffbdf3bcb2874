"""Plots redrawn in place.

A :class:`LivePlot` renders a :class:`app.plots.Plot` (curves, scatters, a mesh and lines as
plain arrays) with HoloViews to a Bokeh figure once. A redraw takes the new plot and, when
it has the same layers as the drawn one, only writes their arrays into the figure's
existing glyph sources (and moves the lines): no HoloViews element or plot update and no new
or moved Bokeh models, so the browser gets the new columns and repaints. A plot with other
layers, or with a layer the push does not handle, is rendered afresh. Axes without fixed
limits are fitted to the new data with HoloViews' padding (as its ``framewise`` option
does).

Measured (docs/dashboard.md): HoloViews' update of an overlay and Bokeh's recompute of the
model graph it caused (HoloViews removes and re-adds an outside legend on every update)
took about two thirds of the server's time per slider release; building the HoloViews
elements that the push then only read took most of the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import holoviews as hv
import numpy as np
import panel as pn
from bokeh.document import Document
from bokeh.models import Div, Range1d
from holoviews.core.util import dimension_sanitizer, range_pad

from .plots import Layer, Plot
from .work import attempt

LINES = (hv.VLine, hv.HLine)


def signature(plot: Plot) -> tuple:
    """What a push keeps: each layer's type, dimensions, label, style (and a mesh's grid),
    and the frame options."""
    return (tuple((layer.kind.__name__, layer.dims, layer.label, repr(sorted(layer.style.items())),
                   _grid(layer)) for layer in plot.layers),
            repr(sorted(plot.opts.items())))


def _grid(layer: Layer) -> bytes:
    """A QuadMesh's cell coordinates (a push replaces only its values), else b''."""
    if layer.kind is not hv.QuadMesh:
        return b""
    return b"".join(np.asarray(v, float).tobytes() for v in layer.data[:2])


def _same(old, new) -> bool:
    return np.array_equal(np.asarray(old), np.asarray(new), equal_nan=True)


def _setter(subplot, layer: Layer, element: hv.Element):
    """A function writing a layer of ``layer``'s kind into ``subplot``'s glyph (columns
    that did not change are not sent), or None when the push does not handle that layer
    (it is then rendered afresh); ``element`` is the layer as HoloViews drew it."""
    glyph = subplot.handles.get("glyph")
    source = subplot.handles.get("source")
    if layer.kind in LINES:
        return lambda new: setattr(glyph, "location", new.data)
    if layer.kind is hv.QuadMesh:
        return _mesh_setter(subplot, layer, element)
    if layer.kind not in (hv.Curve, hv.Scatter) or source is None:
        return None
    x, y = getattr(glyph, "x", None), getattr(glyph, "y", None)
    if not (isinstance(x, str) and isinstance(y, str)) or set(source.data) != {x, y}:
        return None  # columns mapped to colour, size, ... : HoloViews' own update needed

    def push(new: Layer):
        cols = dict(zip((x, y), new.data, strict=True))
        changed = {k: v for k, v in cols.items() if not _same(source.data[k], v)}
        if len(changed) == 2 or any(len(v) != len(source.data[x]) for v in changed.values()):
            source.data = cols
        elif changed:  # one column: only it is sent
            source.data.update(changed)
    return push


def _mesh_setter(subplot, layer: Layer, element: hv.QuadMesh):
    """A QuadMesh on a rectangular grid (HoloViews draws one ``Quad`` per cell, the values
    in column ``z``, colours from a framewise colour mapper): a push replaces the values
    and the mapper's range; the grid is part of the :func:`signature`."""
    source, mapper = subplot.handles.get("source"), subplot.handles.get("color_mapper")
    z = dimension_sanitizer(element.vdims[0].name)
    if (source is None or mapper is None or z not in source.data
            or type(subplot.handles.get("glyph")).__name__ != "Quad" or subplot.invert_axes
            # HoloViews' cell order is the transpose of z (y, x) when it keeps z as given
            or not _same(element.dimension_values(2, flat=False), layer.data[2])):
        return None

    def push(new: Layer):
        values = np.asarray(new.data[2], float).T.flatten()
        if not _same(source.data[z], values):
            source.data[z] = values
        finite = values[np.isfinite(values)]
        if finite.size:
            mapper.update(low=finite.min(), high=finite.max())
    return push


def _extent(values, log: bool) -> tuple[float, float]:
    """Finite (for a log axis: positive) minimum and maximum of ``values``, or NaNs."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)] if log else v[np.isfinite(v)]
    return (v.min(), v.max()) if v.size else (np.nan, np.nan)


def _axes(plot, subplots) -> tuple[list, list]:
    """The axes without fixed limits, as (range, axis index, log), and each layer's
    padding per side on (x, y)."""
    fig = plot.state
    axes = [(rng, axis, bool(log)) for axis, (rng, limits, log) in
            enumerate(((fig.x_range, plot.xlim, plot.logx), (fig.y_range, plot.ylim, plot.logy)))
            if isinstance(rng, Range1d) and not np.isfinite(limits).all()]
    pads = [sp.padding if isinstance(sp.padding, tuple) else (sp.padding,) * 2
            for sp in subplots]
    return axes, pads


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


@dataclass(frozen=True, eq=False)
class Drawing:
    """A plot rendered to a Bokeh figure, with what a push into it needs (see
    :func:`draw`)."""

    figure: object
    setters: list | None
    signature: tuple
    axes: list
    pads: list


def draw(plot: Plot) -> Drawing:
    """Render ``plot`` with HoloViews to a new Bokeh figure, on the session's document's
    thread (:meth:`LivePlot.show`). (Drawn in a worker thread on a throwaway document, the
    figures of tabs opened by ten sessions at once broke a client's session now and then:
    a message referenced a model the browser did not have; docs/performance.md.)"""
    overlay = plot.element()
    drawn = hv.renderer("bokeh").get_plot(overlay, doc=Document())
    subplots, elements = list(drawn.subplots.values()), list(overlay.values())
    setters = None
    if len(subplots) == len(plot.layers):
        setters = [_setter(*args) for args in zip(subplots, plot.layers, elements,
                                                  strict=True)]
    axes, pads = _axes(drawn, subplots)
    return Drawing(drawn.state, None if setters is None or None in setters else setters,
                   signature(plot), axes, pads)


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
        return d is not None and d.setters is not None and signature(plot) == d.signature

    def compute(self) -> Plot | Exception:
        """The current ``plot()``, or the exception it raised."""
        return attempt(self._plot)

    def show(self, plot: Plot | Exception) -> None:
        """Draw ``plot``: push its arrays, or render it when its layers differ from the
        drawn ones. An exception is shown as text instead of the plot (the next plot is
        rendered afresh)."""
        if isinstance(plot, Exception):
            self._drawing = None
            self.pane.object = text_div(f"Could not compute this plot: {plot}")
            return
        if not self._pushes(plot):
            self._drawing = draw(plot)
            self.pane.object = self._drawing.figure
            return
        for push, layer in zip(self._drawing.setters, plot.layers, strict=True):
            push(layer)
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

    def show(self, text: str | Exception) -> None:
        """Show the Markdown ``text``, or an exception as plain text."""
        failed = isinstance(text, Exception)
        if failed:
            self._error.text = f"Could not compute this view: {text}"
        elif text != self._markdown.object:
            self._markdown.object = text
        self._markdown.visible, self.pane[1].visible = not failed, failed
