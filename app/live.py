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

from collections.abc import Callable
from html import escape

import holoviews as hv
import numpy as np
import panel as pn
from bokeh.models import Div, Range1d
from holoviews.core.util import dimension_sanitizer, range_pad

LINES = (hv.VLine, hv.HLine)


def layers(element: hv.Element) -> list:
    """The elements drawn: an overlay's layers in order, or the element itself."""
    return list(element.values()) if isinstance(element, hv.Overlay) else [element]


def signature(element: hv.Element) -> tuple:
    """What a push keeps: the type, group and label of each layer (and a mesh's grid), and
    the frame options (title, size, limits, legend)."""
    frame = hv.Store.lookup_options("bokeh", element, "plot").kwargs
    return (tuple((type(el).__name__, el.group, el.label, _grid(el)) for el in layers(element)),
            tuple(sorted((k, repr(v)) for k, v in frame.items())))


def _grid(element) -> bytes:
    """A QuadMesh's cell coordinates (a push replaces only its values), else b''."""
    if not isinstance(element, hv.QuadMesh):
        return b""
    return b"".join(np.asarray(element.dimension_values(d, expanded=False), float).tobytes()
                    for d in (0, 1))


def _same(old, new) -> bool:
    return np.array_equal(np.asarray(old), np.asarray(new), equal_nan=True)


def _setter(subplot, element):
    """A function writing a layer of ``element``'s type into ``subplot``'s glyph (columns
    that did not change are not sent), or None when the push does not handle that layer
    (it is then rendered afresh)."""
    glyph = subplot.handles.get("glyph")
    source = subplot.handles.get("source")
    if isinstance(element, LINES):
        return lambda el: setattr(glyph, "location", el.data)
    if isinstance(element, hv.QuadMesh):
        return _mesh_setter(subplot, element)
    if not isinstance(element, (hv.Curve, hv.Scatter)) or source is None:
        return None
    x, y = getattr(glyph, "x", None), getattr(glyph, "y", None)
    if not (isinstance(x, str) and isinstance(y, str)) or set(source.data) != {x, y}:
        return None  # columns mapped to colour, size, ... : HoloViews' own update needed

    def push(el):
        new = {x: el.dimension_values(0), y: el.dimension_values(1)}
        if not all(_same(source.data[k], v) for k, v in new.items()):
            source.data = new
    return push


def _mesh_setter(subplot, element):
    """A QuadMesh on a rectangular grid (HoloViews draws one ``Quad`` per cell, the values
    in column ``z``, colours from a framewise colour mapper): a push replaces the values
    and the mapper's range; the grid is part of the :func:`signature`."""
    source, mapper = subplot.handles.get("source"), subplot.handles.get("color_mapper")
    z = dimension_sanitizer(element.vdims[0].name)
    if (source is None or mapper is None or z not in source.data
            or type(subplot.handles.get("glyph")).__name__ != "Quad" or subplot.invert_axes):
        return None

    def push(el):
        values = el.dimension_values(2, flat=False).T.flatten()  # HoloViews' cell order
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


def _fit(axes, pads, drawn) -> None:
    """Set each free axis to the union of the drawn layers' extents, each padded by its
    own padding, as HoloViews' ``framewise`` does; a line (VLine, HLine) counts on its own
    axis."""
    for rng, axis, log in axes:
        ends = []
        for el, pad in zip(drawn, pads, strict=True):
            if isinstance(el, LINES):
                if (axis == 0) == isinstance(el, hv.VLine):
                    ends.append(_extent([el.data], log))
            else:
                lo, hi = _extent(el.dimension_values(axis), log)
                ends.append(range_pad(lo, hi, pad[axis], log) if lo < hi and pad[axis] else
                            (lo, hi))
        ends = [e for e in ends if np.isfinite(e).all()]
        if not ends:
            continue  # nothing to fit: keep the range
        lo, hi = min(e[0] for e in ends), max(e[1] for e in ends)
        if lo == hi:  # one value: a span of one decade (log) or of 2 around it
            lo, hi = (lo / 10, hi * 10) if log else (lo - 1, hi + 1)
        rng.start, rng.end = lo, hi


class LivePlot:
    """``element()`` drawn in a Bokeh pane; :meth:`redraw` draws the current
    ``element()`` in place (see the module docstring)."""

    def __init__(self, element: Callable[[], hv.Element], sizing_mode: str = "stretch_width"):
        self._element = element
        self.pane = pn.pane.Bokeh(sizing_mode=sizing_mode)
        self._setters: list | None = None
        self._signature: tuple = ()
        self._axes: list = []
        self._pads: list = []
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
        self._axes, self._pads = _axes(plot, subplots)
        self.pane.object = plot.state

    def redraw(self) -> None:
        """Draw the current ``element()``: push its data, or render it when its layers
        differ from the drawn ones. If ``element()`` fails, the pane shows the error instead
        of the plot (the next redraw renders afresh)."""
        try:
            element = self._element()
        except Exception as exc:  # noqa: BLE001 - a plot must never break the session
            self._setters = None
            self.pane.object = Div(text=f"<b>Could not compute this plot:</b> {escape(str(exc))}")
            return
        if self._setters is None or signature(element) != self._signature:
            self._render(element)
            return
        drawn = layers(element)
        for push, el in zip(self._setters, drawn, strict=True):
            push(el)
        _fit(self._axes, self._pads, drawn)
