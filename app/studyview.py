"""The "Study" view: browse the studies stored under ``tether-dashboard --studies DIR``.

Pick a store, a result, the two dimensions of the map and the other dimensions' values;
hover a cell for its numbers and click it for that case's time history (computed off the
event loop, :mod:`app.work`). The stores are listed from the directory the operator named;
a visitor only chooses among them (no path from a page is ever opened).
"""

from __future__ import annotations

import functools
from pathlib import Path

import holoviews as hv
import numpy as np
import panel as pn
import param
from bokeh.events import Tap

from tethermodel.studies import FLAGS, GRID, OUTPUTS, Spec, dataset

from . import plots
from .compute import study_case
from .live import draw, text_div
from .work import Session

VARIABLES = tuple(n for n in OUTPUTS if n not in FLAGS)


class Studies:
    """The directory of stored studies (``tether-dashboard --studies``), or None."""

    directory: Path | None = None


def stores(directory: Path) -> list[str]:
    """The names of the Zarr stores of studies directly in ``directory``, sorted."""
    return sorted(p.name for p in Path(directory).iterdir()
                  if p.is_dir() and p.suffix == ".zarr" and (p / "zarr.json").exists())


@functools.lru_cache(maxsize=8)
def _load(path: str, stamp: float):
    """(spec, dataset) of the store at ``path`` (``stamp``: its modification time, so a
    study still being written is read again)."""
    import zarr

    group = zarr.open_group(path, mode="r")
    spec = Spec.from_json(str(group.attrs["spec"]))
    data = {name: np.asarray(group[name][:]) for name in group.array_keys() if name != "done"}
    return spec, dataset(spec, data)


def load(name: str):
    """(spec, dataset) of the listed store ``name``."""
    if Studies.directory is None or name not in stores(Studies.directory):
        raise ValueError("no such study")
    path = Studies.directory / name
    # a chunk written adds a file to done/c: that directory's time tells a grown study
    stamps = [p.stat().st_mtime for p in (path / "zarr.json", path / "done" / "c")
              if p.exists()]
    try:
        return _load(str(path), max(stamps))
    except (KeyError, OSError) as exc:  # (ValueError: not a study's spec, as it is)
        raise ValueError(f"{name} is not a readable study ({type(exc).__name__})") from None


class StudyView(pn.viewable.Viewer):
    """A map of one result of a stored study over two of its dimensions, the others at the
    chosen values, and the clicked case's time history."""

    store = param.Selector(objects=[], doc="A stored study")
    variable = param.Selector(default="peak2", objects=list(VARIABLES))
    x = param.Selector(objects=[])
    y = param.Selector(objects=[])
    title = "Study"

    def __init__(self, session: Session | None = None, **params):
        names = stores(Studies.directory) if Studies.directory is not None else []
        super().__init__(**params)
        self.session = session or Session()
        self.param.store.objects = names
        self._at: dict = {}
        self._map = pn.pane.Bokeh(sizing_mode="stretch_width")
        self._text = pn.pane.Bokeh(text_div(), sizing_mode="stretch_width")
        self._history = pn.Column(sizing_mode="stretch_width")
        self._sliders = pn.Column()
        if names:
            chosen = self.store if self.store in names else names[0]
            with param.parameterized.discard_events(self):
                self.store = chosen
            self._choose_store()

    @param.depends("store", watch=True)
    def _choose_store(self) -> None:
        try:
            spec, _ = load(self.store)
        except ValueError as exc:  # shown as text; the page goes on
            self._map.object, self._sliders.objects = None, []
            self._text.object.text = f"Could not open this study: {exc}"
            return
        dims = [n for n, v in spec.grid if len(v) > 1]
        self.param.x.objects = self.param.y.objects = dims
        self._at = {n: 0 for n, _ in spec.grid}
        if len(dims) >= 2:
            self.param.update(x=dims[0], y=dims[1])
        self._build_sliders()
        self._redraw()

    @param.depends("x", "y", watch=True)
    def _axes(self) -> None:
        self._build_sliders()
        self._redraw()

    @param.depends("variable", watch=True)
    def _redraw(self) -> None:
        try:
            self._map.object = self._draw()
            self._text.object.text = ""
        except ValueError as exc:
            self._map.object = None
            self._text.object.text = str(exc)

    def _build_sliders(self) -> None:
        try:
            spec, _ = load(self.store)
        except ValueError:
            return
        sliders = []
        for name, values in spec.grid:
            if name in (self.x, self.y) or len(values) < 2:
                continue
            s = pn.widgets.DiscreteSlider(label=f"{name} [{GRID[name]}]",
                                          options={f"{v:g}": i for i, v in enumerate(values)},
                                          value=self._at.get(name, 0))
            s.param.watch(lambda e, n=name: self._move(n, e.new), "value_throttled")
            sliders.append(s)
        self._sliders.objects = sliders

    def _move(self, name: str, index: int) -> None:
        self._at[name] = index
        self._redraw()

    def _slice(self):
        spec, ds = load(self.store)
        if self.x is None or self.y is None or self.x == self.y:
            raise ValueError("a map needs two different dimensions with two values or more")
        at = {n: i for n, i in self._at.items() if n not in (self.x, self.y)}
        return spec, ds.isel(at)

    def _draw(self):
        spec, sl = self._slice()
        z = sl[self.variable].transpose(self.y, self.x).values
        unit = OUTPUTS[self.variable][0]
        plot = plots.Plot((plots.Layer(hv.QuadMesh, (sl[self.x].values, sl[self.y].values, z),
                                       (f"{self.x} [{GRID[self.x]}]", f"{self.y} [{GRID[self.y]}]",
                                        f"{self.variable} [{unit}]"),
                                       style={"cmap": "viridis", "colorbar": True,
                                              "tools": ["hover"]}),),
                          {"height": 420, "responsive": True,
                           "title": f"{self.store}: {OUTPUTS[self.variable][1]} [{unit}], "
                                    f"{spec.model} model, {spec.orbits} orbits; click a cell "
                                    "for its time history"})
        fig = draw(plot).figure
        fig.on_event(Tap, self._tapped)
        return fig

    def _tapped(self, event) -> None:
        """A click on the map: the nearest cell's case, its history computed off the loop."""
        spec, sl = self._slice()
        xs, ys = sl[self.x].values, sl[self.y].values
        ix, iy = int(np.argmin(abs(xs - event.x))), int(np.argmin(abs(ys - event.y)))
        index = dict(self._at, **{self.x: ix, self.y: iy})
        self.session.run(("study", id(self)), (lambda: case_history(spec, index),),
                         self._show_history)

    def _show_history(self, result) -> None:
        if isinstance(result, Exception):
            self._history.objects = [pn.pane.Bokeh(text_div(f"Could not compute this case: "
                                                            f"{result}"))]
            return
        label, curves = result
        self._history.objects = [pn.pane.Bokeh(text_div(label))] + [
            pn.pane.Bokeh(draw(plots.history(curves, j)).figure, sizing_mode="stretch_width")
            for j in (1, 2)]

    def __panel__(self):
        if Studies.directory is None or not self.param.store.objects:
            return pn.pane.Bokeh(text_div("No stored studies (tether-dashboard --studies DIR "
                                          "lists the Zarr stores there)."))
        return pn.Column(pn.Row(pn.Param(self.param, parameters=["store", "variable", "x", "y"],
                                         show_name=False), self._sliders),
                         self._text, self._map, self._history, sizing_mode="stretch_width")


def case_history(spec: Spec, index: dict):
    """(label, {model: (orbits, alpha1 [deg], alpha2 [deg])}) of the case at ``index``
    (dimension -> position) of a study, run as the study ran it (on the cluster when the
    dashboard has one: :func:`app.compute.study_case`)."""
    values = dict(spec.grid)
    flat = int(np.ravel_multi_index([index[n] for n in spec.order], spec.shape))
    label = ", ".join(f"{n} = {values[n][index[n]]:g} {GRID[n]}" for n in spec.names)
    return label, {spec.model: study_case(spec, flat)}
