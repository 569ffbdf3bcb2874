"""Plots redrawn in place.

A :class:`LivePlot` renders a HoloViews element (an overlay of curves, scatters and lines)
to a Bokeh figure once. A redraw builds the new element and, when it has the same layers
as the drawn one, only writes their data into the figure's existing glyph sources (and
moves the lines): no HoloViews plot update and no new or moved Bokeh models, so the
browser gets the new columns and repaints. An element with other layers, or with a layer
the push does not handle, is rendered afresh. Axes without fixed limits are fitted to the
new data with HoloViews' padding (as its ``framewise`` option does).

Measured (docs/dashboard.md): HoloViews' update of an overlay and Bokeh's recompute of the
model graph it caused (HoloViews removes and re-adds an outside legend on every update)
took about two thirds of the server's time per slider release.
"""

from __future__ import annotations

import holoviews as hv
import numpy as np
import panel as pn
from bokeh.models import Range1d
from holoviews.core.util import range_pad

LINES = (hv.VLine, hv.HLine)


def layers(element) -> list:
    """The elements drawn: an overlay's layers in order, or the element itself."""
    return list(element.values()) if isinstance(element, hv.Overlay) else [element]


def signature(element) -> tuple:
    """What a push keeps: the type, group and label of each layer, and the frame options
    (title, size, limits, legend)."""
    frame = hv.Store.lookup_options("bokeh", element, "plot").kwargs
    return (tuple((type(el).__name__, el.group, el.label) for el in layers(element)),
            tuple(sorted((k, repr(v)) for k, v in frame.items())))


def _setter(subplot, element):
    """A function writing a layer of ``element``'s type into ``subplot``'s glyph, or None
    when the push does not handle that layer (it is then rendered afresh)."""
    glyph = subplot.handles.get("glyph")
    if isinstance(element, LINES):
        return lambda el: setattr(glyph, "location", el.data)
    source = subplot.handles.get("source")
    if not isinstance(element, (hv.Curve, hv.Scatter)) or source is None:
        return None
    x, y = getattr(glyph, "x", None), getattr(glyph, "y", None)
    if not (isinstance(x, str) and isinstance(y, str)) or set(source.data) != {x, y}:
        return None  # columns mapped to colour, size, ... : HoloViews' own update needed

    def push(el):
        source.data = {x: el.dimension_values(0), y: el.dimension_values(1)}
    return push


def _extent(values, log: bool) -> tuple[float, float]:
    """Finite (for a log axis: positive) minimum and maximum of ``values``, or NaNs."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)] if log else v[np.isfinite(v)]
    return (v.min(), v.max()) if v.size else (np.nan, np.nan)


def _axes(plot, subplots):
    """For each axis without fixed limits: (range, axis index, padding per side, log)."""
    fig = plot.state
    pads = [sp.padding if isinstance(sp.padding, tuple) else (sp.padding,) * 2
            for sp in subplots]
    out = []
    for axis, (rng, limits, log) in enumerate(((fig.x_range, plot.xlim, plot.logx),
                                              (fig.y_range, plot.ylim, plot.logy))):
        if isinstance(rng, Range1d) and not np.isfinite(limits).all():
            pad = max((p[axis] for p in pads if isinstance(p[axis], (int, float))), default=0)
            out.append((rng, axis, pad, bool(log)))
    return out


def _fit(axes, drawn) -> None:
    """Set each free axis to the extent of the drawn layers, padded as HoloViews pads it
    (``framewise``); a line (VLine, HLine) counts on its own axis."""
    for rng, axis, pad, log in axes:
        ends = []
        for el in drawn:
            if isinstance(el, LINES):
                if (axis == 0) == isinstance(el, hv.VLine):
                    ends.append(_extent([el.data], log))
            else:
                ends.append(_extent(el.dimension_values(axis), log))
        lo, hi = np.nanmin([e[0] for e in ends]), np.nanmax([e[1] for e in ends])
        if not np.isfinite([lo, hi]).all():
            continue  # nothing to fit: keep the range
        if lo == hi:  # one value: a span of one decade (log) or of 2 around it
            lo, hi = (lo / 10, hi * 10) if log else (lo - 1, hi + 1)
        rng.start, rng.end = range_pad(lo, hi, pad, log)


class LivePlot:
    """``element()`` drawn in a Bokeh pane; :meth:`redraw` draws the current
    ``element()`` in place (see the module docstring)."""

    def __init__(self, element, sizing_mode: str = "stretch_width"):
        self._element = element
        self.pane = pn.pane.Bokeh(sizing_mode=sizing_mode)
        self._setters: list | None = None
        self._signature: tuple = ()
        self._axes: list = []
        self._render(element())

    def _render(self, element) -> None:
        plot = hv.renderer("bokeh").get_plot(element)
        subplots = (list(plot.subplots.values()) if isinstance(element, hv.Overlay)
                    else [plot])
        drawn = layers(element)
        setters = None
        if len(subplots) == len(drawn):
            setters = [_setter(sp, el) for sp, el in zip(subplots, drawn, strict=True)]
        self._setters = None if setters is None or None in setters else setters
        self._signature = signature(element)
        self._axes = _axes(plot, subplots)
        self.pane.object = plot.state

    def redraw(self) -> None:
        """Draw the current ``element()``: push its data, or render it when its layers
        differ from the drawn ones."""
        element = self._element()
        if self._setters is None or signature(element) != self._signature:
            self._render(element)
            return
        drawn = layers(element)
        for push, el in zip(self._setters, drawn, strict=True):
            push(el)
        _fit(self._axes, drawn)
