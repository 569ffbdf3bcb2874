"""Thin renderers: each view turns model results from :mod:`app.compute` into plots.

A slider release redraws a view's plots in place (:class:`app.live.LivePlot`), so it only
sends new data to the browser; a change of which curves exist (the ``structure``
parameters: models, overlays) rebuilds the view.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import threading
from contextlib import nullcontext

import numpy as np
import panel as pn
import param

from . import compute, plots
from .inputs import Inputs
from .live import KEEP, LivePlot, LiveText, text_div
from .plots import LABELS
from .state import DashboardState
from .work import Session


def _guard(render):
    """Run a renderer; show a message (as text) instead of failing the session."""
    def wrapped(*args, **kwargs):
        try:
            return render(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a view must never break the session
            return pn.pane.Bokeh(text_div(f"Could not compute this view: {exc}"))
    return wrapped


# the resolution stage of the work in this thread (compute.COARSE, MEDIUM, FINE): a view's
# stages compute in worker threads while the document's thread may build at FINE
_LEVEL = threading.local()


def level() -> int:
    """The resolution stage the current thread computes; FINE outside a redraw's stages
    (the exported figures, the report)."""
    return getattr(_LEVEL, "level", compute.FINE)


@contextlib.contextmanager
def _thread_values(**values):
    """Set attributes of this thread's _LEVEL for the block, then restore what they were
    (so that the blocks nest: a view drawn without a server runs its stages inline, inside
    an exported figure's :func:`at_level`)."""
    missing = object()
    before = {k: getattr(_LEVEL, k, missing) for k in values}
    for k, v in values.items():
        setattr(_LEVEL, k, v)
    try:
        yield
    finally:
        for k, v in before.items():
            if v is missing:
                delattr(_LEVEL, k)
            else:
                setattr(_LEVEL, k, v)


def at_level(lv: int):
    """Compute at the resolution of stage ``lv`` in this thread (an exported figure): a
    context manager."""
    return _thread_values(level=lv)


def stage() -> int | None:
    """The index of the redraw's stage the current thread computes (a view may keep what an
    earlier stage drew, :data:`app.live.KEEP`); None outside a redraw (the exported figures,
    the report, the time player's frames)."""
    return getattr(_LEVEL, "stage", None)


def first_stage() -> bool:
    """Whether the current thread computes a redraw's first stage (the one a release waits
    for: a view may leave some plots to its next stage, :data:`app.live.KEEP`)."""
    return stage() == 0


class View(pn.viewable.Viewer):
    """Base: ``build`` makes the view for the current ``structure`` values; its plots and
    texts (:meth:`live`, :meth:`live_text`) are redrawn when one of its ``data`` parameters
    changes while the view is ``visible`` (a view in a hidden tab is not redrawn, and
    catches up when shown). A redraw computes off the event loop (:mod:`app.work`) and
    pushes the results in place. A redraw runs one stage per entry of ``levels``, each
    computing at that resolution (:func:`level`): the first paints at once, the later ones
    refine in the background and a newer release stops them (:func:`app.work.check`)."""

    state = param.ClassSelector(class_=DashboardState)
    session = param.ClassSelector(class_=Session, default=None,
                                  doc="Where redraws compute (default: in the caller)")
    visible = param.Boolean(True, doc="Whether the view is on screen (set by the tabs)")
    structure: tuple = ()
    data: tuple = ()
    levels: tuple[int, ...] = (compute.FINE,)  # the stages of a redraw
    # whether the first stage holds a core for most of a second, or is one of a tab whose
    # stages under many users do (app.work.Pool keeps such a stage off one thread, so that
    # it delays no other view's first paint); a tuple: that flag for each of the leading
    # stages a release waits for (app.work.Session.run)
    heavy: bool | tuple[bool, ...] = False
    title = ""  # the tab's title
    figure: str | None = None  # the view's name as an exported figure (app.report.figure)
    columns = 1  # of the exported figure
    by_column = False  # whether build() draws the exported plots column by column

    def __init__(self, **params):
        super().__init__(**params)
        if self.session is None:
            self.session = Session()
        self._items: list[LivePlot | LiveText] = []
        self._exported: list[LivePlot] = []
        self._stale = False
        self.state.param.watch(self._changed, list(self.data))
        self.param.watch(self._shown, "visible")

    def _changed(self, *_) -> None:
        if self.visible:
            self._redraw()
        else:
            self._stale = True

    def _shown(self, event) -> None:
        if event.new and self._stale:
            self._redraw()

    def _compute(self) -> list:
        """[the items, their results, the figures to be drawn afresh for them] (a stage:
        those figures are drawn here, in the worker thread: :meth:`app.live.LivePlot.drawn`)."""
        items = list(self._items)
        values = [item.compute() for item in items]
        theme = self.session.theme
        return [items, values,
                [item.drawn(v, theme) for item, v in zip(items, values, strict=True)]]

    def inputs(self) -> Inputs:
        """The controls drawn: in a redraw's stage those of the release that queued it (one
        value for every plot, text and title of the stage, however the controls move while
        it computes), elsewhere the current ones."""
        inputs = getattr(_LEVEL, "inputs", None)
        return self.state.inputs() if inputs is None else inputs

    def _stage(self, lv: int, inputs: Inputs, i: int):
        """The redraw's stage ``i``, at resolution ``lv``, for ``inputs``."""
        def computed() -> list:
            with _thread_values(level=lv, stage=i, inputs=inputs):
                return self._compute()
        return computed

    def ahead(self, inputs: Inputs) -> list:
        """Work that a later stage of a redraw for ``inputs`` reads from a cache, computed
        beside the last stage a release waits for (:meth:`app.work.Session.run`); none by
        default."""
        return []

    def _redraw(self) -> None:
        """Compute every plot and text off the loop and push them, stage by stage."""
        self._stale = False
        inputs = self.state.inputs()
        self.session.run(id(self), [self._stage(lv, inputs, i)
                                    for i, lv in enumerate(self.levels)],
                         self._apply, heavy=self.heavy, ahead=self.ahead(inputs),
                         costly=self._attaches)

    def _attaches(self, result) -> bool:
        """Whether applying ``result`` attaches new Bokeh models (a plot drawn afresh:
        the costly apply of a tab's first paint)."""
        if isinstance(result, Exception):
            return True
        items, values = result[:2]
        return items == self._items and any(item.attaches(value) for item, value
                                            in zip(items, values, strict=True))

    def _apply(self, result) -> None:
        """Push computed plots and texts, the changes sent to the browser as one message
        (measured: the browser applies and paints them in 0.11-0.13 s instead of
        0.17-0.21 s). A push changes no model references, so Bokeh does not recompute the
        document's model graph. Results for the items of an earlier build are dropped."""
        if isinstance(result, Exception):
            result = [list(self._items), [result] * len(self._items)]
        items, values = result[:2]
        drawn = result[2] if len(result) > 2 else [None] * len(items)  # (_compute)
        if items != self._items:
            return
        doc = pn.state.curdoc
        # a first paint attaches new figures: Bokeh then recomputes the document's model
        # graph once, not once per figure (per figure it took a third of a tab's first paint);
        # a push attaches none, and is not frozen (leaving a freeze recomputes the whole
        # graph: under 10 users that was most of the event loop's time, docs/performance.md)
        fresh = doc is not None and self._attaches(result)
        with pn.io.hold(), (doc.models.freeze() if fresh else nullcontext()):
            for item, value, figure in zip(items, values, drawn, strict=True):
                item.show(value, figure)

    def _build(self, **_):
        self._items, self._exported = [], []  # the plots of an earlier build are gone
        view = self.build()
        # the plots are drawn as a redraw draws them: computed off the loop, stage by
        # stage, then rendered on the session's document
        self._redraw()
        return view

    def __panel__(self):
        deps = {n: self.state.param[n] for n in self.structure}
        # defer_load for the view shown first: a page is served before its plots are built
        # (once the browser has connected), so that opening a page holds the shared event
        # loop briefly (issue 14); a view shown later is built when its tab is opened
        return pn.panel(pn.bind(_guard(self._build), **deps), lazy=True,
                        defer_load=self.visible,
                        loading_indicator=True, sizing_mode="stretch_width")

    def live(self, plot, sizing_mode: str = "stretch_width",
             export: bool = True) -> pn.pane.Bokeh:
        """``plot()`` (an :class:`app.plots.Plot`) drawn and redrawn in place when a data
        parameter changes, and a plot of the exported figure unless ``export`` is False
        (:meth:`figures`). A plot of fixed size needs ``sizing_mode="fixed"``: in a
        stretching pane, each redraw first stretched it and then set it back (two layouts
        in the browser)."""
        drawn = LivePlot(plot, sizing_mode)
        self._items.append(drawn)
        if export:
            self._exported.append(drawn)
        return drawn.pane

    def live_text(self, text) -> pn.Column:
        """Markdown from ``text()``, redrawn with the plots."""
        shown = LiveText(text)
        self._items.append(shown)
        return shown.pane

    def build(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def figures(self) -> list:
        """The view's plots (:class:`app.plots.Plot`) as the exported figure shows them, row
        by row of :attr:`columns`: those :meth:`build` draws (so that the view lists its
        plots once), computed now, but those it draws with ``export=False``. (A view on
        screen keeps its own plots: this build's are dropped.)"""
        drawn = self._items, self._exported
        self._items, self._exported = [], []
        try:
            self.build()
            shown = [item.current() for item in self._exported]
        finally:
            self._items, self._exported = drawn
        if self.by_column:
            rows = len(shown) // self.columns
            shown = [shown[c * rows + r] for r in range(rows) for c in range(self.columns)]
        return shown


class HistoryView(View):
    """alpha1, alpha2 and delta alpha over the chosen orbits for each model and overlay."""

    structure = ("models", "overlays")
    data = compute.HISTORY
    title, figure = "Time histories", "history"

    def curves(self) -> dict:
        """Numerical curves: name -> (orbits, alpha1 [deg], alpha2 [deg])."""
        inputs = self.inputs()
        out = {model: compute.history(inputs, model) for model in inputs.models}
        if "eq5" in inputs.overlays:
            out["eq5"] = compute.history(inputs, "note-linear")
        return out

    def approximations(self) -> dict:
        inputs = self.inputs()
        return {name: compute.approx(inputs, name) for name in inputs.overlays
                if name != "eq5"}

    def angle(self, j: int):
        curves = dict(self.curves())
        curves.update({n: v[:3] for n, v in self.approximations().items()})
        inputs = self.inputs()
        return plots.history(curves, j, f"{plots.ANGLES[j][1].split(' [')[0]}: " + plots.caption(
            inputs, f"{inputs.orbits} orbits", f"{'with' if inputs.drag else 'no'} drag"))

    def errors(self) -> str:
        rows = [f"| {LABELS[n]} | {100 * err['rel1']:.1f}% | {100 * err['rel2']:.1f}% |"
                for n, (_, _, _, err) in self.approximations().items() if err]
        if not rows:
            return ""
        return ("Approximation error vs. Eq. (5) numerics (from rest, no drag), max |error| / "
                "max |alpha|:\n\n| approximation | alpha1 | alpha2 |\n|---|---|---|\n"
                + "\n".join(rows))

    def build(self):
        panes = [self.live(lambda j=j: self.angle(j)) for j in (1, 2, 3)]
        return pn.Column(*panes, self.live_text(self.errors), sizing_mode="stretch_width")

    def csv(self) -> io.StringIO:
        """The drawn numerical time histories as CSV."""
        buf = io.StringIO()
        buf.write("curve,orbits,alpha1_deg,alpha2_deg\n")
        for name, (t, a1, a2) in self.curves().items():
            for row in zip(t, a1, a2, strict=True):
                buf.write(f"{name},{row[0]:.6f},{row[1]:.9g},{row[2]:.9g}\n")
        buf.seek(0)
        return buf


class ModesView(View):
    """Eigenfrequencies, mode shapes as the tether chain and omega vs eps_L."""

    data = compute.MODES
    title, figure, columns = "Eigenmodes", "modes", 2

    def rows(self):
        return compute.modes_rows(self.inputs())

    def table(self) -> str:
        return plots.modes_table(self.rows())

    def omegas(self):
        inputs = self.inputs()
        grid, curves = compute.omega_curves(inputs)
        plot = plots.omegas(grid, curves, inputs.eps_L, self.rows())
        title = (f"eigenfrequencies at e = 0: {plots.EPS_M} = {inputs.eps_m:g}, current "
                 f"{plots.EPS_L} = {inputs.eps_L:g}, lower probe {inputs.probe_altitude:g} km")
        return dataclasses.replace(plot, opts={**plot.opts, "title": title})

    def chain(self, j: int):
        return plots.mode_chain(self.rows(), j)

    def build(self):
        return pn.Column(self.live_text(self.table),
                         pn.Row(self.live(lambda: self.chain(0), "fixed"),
                                self.live(lambda: self.chain(1), "fixed")),
                         self.live(self.omegas), sizing_mode="stretch_width")


class BifurcationView(View):
    """Perigee samples vs e with and without drag (the Note's Fig. 1) for every chosen
    model side by side, and each model's phase portrait at the current e."""

    structure = ("models",)
    data = tuple(n for n in compute.BIFURCATION if n != "models")
    # the first stage draws the first model only (a release's cost does not grow with the
    # models chosen); the second adds the others, coarse; then all refine
    levels = (compute.COARSE, compute.COARSE, compute.MEDIUM, compute.FINE)
    title, figure = "Bifurcation (Fig. 1)", "fig1"
    by_column = True  # a column per model

    def computed(self, model: str):
        inputs = self.inputs().replace(models=(model,))
        return compute.bifurcation(inputs, level=level())

    def _title(self, model: str, data: dict) -> str:
        s = self.inputs()
        es, states, _ = data[False]
        return (f"Fig. 1, {model} model, from rest: {len(es)} e x {states.shape[1] - 1} perigees, "
                f"{plots.EPS_M} = {s.eps_m:g}, {plots.EPS_L} = {s.eps_L:g}, {plots.air(s)}, "
                f"lower probe {s.probe_altitude:g} km")

    def _ylim(self, j: int) -> tuple[float, float]:
        """alpha_{j+1}'s axis [deg], shared by the models' columns (:func:`plots.fig1_ylim`)
        over the models computed at this stage (the first stage: the first model only)."""
        inputs = self.inputs()
        return plots.fig1_ylim([self.computed(m) for m in (
            (inputs.model,) if first_stage() else inputs.models)], j)

    def angle(self, model: str, j: int):
        if first_stage() and model != self.inputs().model:
            return KEEP
        first = model == self.inputs().model and j == 0  # one legend for all panels
        data = self.computed(model)
        return plots.bifurcation(data, j, self.inputs().e,
                                 self._title(model, data) if j == 0 else "", legend=first,
                                 ylim=self._ylim(j))

    def phase(self, model: str):
        if first_stage() and model != self.inputs().model:
            return KEEP
        data = compute.phase(self.inputs(), model, level=level())
        return plots.phase(data, 1, f"{model}: perigee states at e = {self.inputs().e:g} "
                                    f"({len(data[False]) - 1} perigees)")

    @property
    def columns(self) -> int:
        return len(self.inputs().models)

    def build(self):
        return pn.Column(pn.Row(*(pn.Column(self.live(lambda m=m: self.angle(m, 0)),
                                            self.live(lambda m=m: self.angle(m, 1)),
                                            self.live(lambda m=m: self.phase(m)),
                                            sizing_mode="stretch_width")
                                  for m in self.inputs().models),
                                sizing_mode="stretch_width"), sizing_mode="stretch_width")

    def csv(self) -> io.StringIO:
        """Perigee samples of every chosen model as CSV."""
        buf = io.StringIO()
        buf.write("model,drag,e,perigee,alpha1,alpha2,dalpha1,dalpha2,irregular\n")
        for model in self.inputs().models:
            for drag, (es, st, bad) in self.computed(model).items():
                for i, e in enumerate(es):
                    for k, y in enumerate(st[i]):
                        buf.write(f"{model},{int(drag)},{e:.6g},{k},{y[0]:.9g},{y[1]:.9g},"
                                  f"{y[2]:.9g},{y[3]:.9g},{int(bad[i])}\n")
        buf.seek(0)
        return buf


class MapView(View):
    """Max pitch amplitudes of both links over (eps_m, eps_L) without and with drag (the
    Note's Fig. 2), on one fixed log colour scale so that the maps compare."""

    structure = ("models",)
    # (eps_m, eps_L: the current-point marker; drag: both settings are drawn)
    data = ("eps_m", "eps_L") + tuple(n for n in compute.MAP if n not in ("models", "drag"))
    # the first stage draws the two maps of the drag setting chosen (one run); the second
    # adds the other setting's, coarse; then all refine
    levels = (compute.COARSE, compute.COARSE, compute.MEDIUM, compute.FINE)
    title, figure, columns = "Parameter map (Fig. 2)", "fig2", 2

    def computed(self, drag: bool) -> tuple[int, tuple]:
        """(the level drawn, the map): this stage's, or in a redraw a finer one cached
        already (a marker move draws no coarser map than the one drawn)."""
        return compute.parameter_map_drawn(self.inputs(), drag, level=level(),
                                           finer=stage() is not None)

    def plot(self, j: int, drag: bool):
        if first_stage() and drag != self.inputs().drag:
            return KEEP
        lv, (xs, ys, a1, a2, tumbled) = self.computed(drag)
        s = self.inputs()
        n = compute.MAP_LEVELS[lv]
        title = (f"Fig. 2, {s.model} model, max |{plots.ALPHA[j]}|, "
                 f"{'with' if drag else 'no'} drag, e = {s.e:g}, {plots.air(s)}, lower probe "
                 f"{s.probe_altitude:g} km, {n} x {n} grid, {compute.MAP_ORBITS} orbits")
        return plots.parameter_map(xs, ys, a1 if j == 1 else a2, s.model, title,
                                   (s.eps_m, s.eps_L), tumbled, j)

    def caption(self) -> str:
        if first_stage():  # (it counts both drag settings' tumbled cells)
            return KEEP
        s = self.inputs()
        tumbled = [int(self.computed(d)[1][4].sum()) for d in (False, True)]
        lo, hi = plots.MAP_CLIM
        return (f"**{s.model} model, e = {s.e:g}**: max over {compute.MAP_ORBITS} "
                f"orbits from rest, without drag (top) and with it (bottom); one log colour "
                f"scale, {lo:g}-{hi:g} deg (smaller values drawn at {lo:g}); tumbled cells "
                f"marked: {tumbled[0]} without drag, {tumbled[1]} with.")

    def build(self):
        return pn.Column(self.live_text(self.caption),
                         *(pn.Row(self.live(lambda d=d: self.plot(1, d)),
                                  self.live(lambda d=d: self.plot(2, d)),
                                  sizing_mode="stretch_width") for d in (False, True)),
                         sizing_mode="stretch_width")


class DragView(View):
    """Density profile, probe altitudes and the steady drag pitch."""

    data = compute.DRAG
    title = "Drag"

    def summary(self):
        return compute.drag_summary(self.inputs())

    def plot(self):
        h, rho, alts, *_ = self.summary()
        plot = plots.density(h, rho, alts)
        s = self.inputs()
        title = (f"{plot.opts['title']}: {plots.air(s, named=True)}, lower probe "
                 f"{s.probe_altitude:g} km")
        return dataclasses.replace(plot, opts={**plot.opts, "title": title})

    def table(self) -> str:
        return plots.drag_table(self.summary())

    def build(self):
        return pn.Column(self.live(self.plot), self.live_text(self.table),
                         sizing_mode="stretch_width")


class MissionCard(View):
    """The mission in SI beside the sliders: lengths, masses, altitudes, period and the
    hanging tensions on every release; on request (a button) the steady pitch and tensions,
    the orbiter's drag budget and the feasibility verdict with its criterion. Those are
    root finds and an altitude sweep in Python, holding the interpreter: computed on every
    release of every session they slowed every tab (docs/performance.md)."""

    data = compute.CARD
    levels = (compute.COARSE,)

    def card(self) -> str:
        return plots.mission_card(compute.mission_card(self.inputs(), full=False))

    def _check(self, *_) -> None:
        inputs = self.inputs()
        self._answer.object = ""
        self._verdict.text = "Computing the steady pitch, the drag budget and the altitude sweep..."

        def answer():
            rows = compute.mission_card(inputs, full=True)
            return plots.mission_card(rows), compute.feasibility_verdict(inputs)

        self.session.run(("feasibility", id(self)), (answer,), self._show)

    def _show(self, result) -> None:
        # (the one Div's text is set: a new Div on every release made Bokeh recompute the
        # document's model graph, in every session)
        if isinstance(result, Exception):
            self._verdict.text = f"Could not compute the feasibility: {result}"
            return
        self._answer.object, self._verdict.text = result

    def _clear(self, *_) -> None:
        if self._answer.object:
            self._answer.object = ""
        if self._verdict.text:
            self._verdict.text = ""

    def build(self):
        button = pn.widgets.Button(label="Steady pitch, drag budget, feasibility",
                                   color="default", sizing_mode="stretch_width",
                                   description="Solve the steady drag pitch, the orbiter's "
                                               "drag budget and the altitude sweep of the "
                                               "feasibility verdict for these inputs (a "
                                               "few seconds)")
        button.on_click(self._check)
        # (numbers only: Markdown of the card's rows, as the card itself)
        self._answer = pn.pane.Markdown("", sizing_mode="stretch_width")
        self._verdict = text_div("")
        self.state.param.watch(self._clear, list(self.data))
        return pn.Column(self.live_text(self.card), button, self._answer,
                         pn.pane.Bokeh(self._verdict, sizing_mode="stretch_width"),
                         sizing_mode="stretch_width")


class LumpedView(View):
    """Beyond the Note: the lumped-mass tether (mass, elasticity, 3-D, rotating air;
    :mod:`tethermodel.lumped`) beside the chosen rigid models, its chain animated by a
    time player, and its frequency ladder."""

    structure = ("models",)
    data = compute.LUMPED
    title = "Beyond the Note"
    # the first stage draws the run's first PREFIX orbits (the run's own beginning, which
    # the whole run continues), with the frequency ladder; the second the whole run (about
    # 1.5 s of one core on the default chain), both waited for by a release; the third, a
    # refinement, adds the resolution of the run's figures (runs at half and at twice the
    # beads) to the table, every plot kept as it is. Both leading stages are heavy, the
    # first one too: ten users on this tab make even the first orbits a core's whole work,
    # and as cheap stages they held up another tab's first paint (docs/performance.md); as
    # heavy ones they leave the other thread to it
    heavy = (True, True)
    levels = (compute.FINE, compute.FINE, compute.FINE)
    PREFIX = compute.LUMPED_PREFIX  # [orbits] of the first stage's run
    figure = "lumped"
    FRAMES = 200  # positions of the time player

    def _prefix(self) -> bool:
        """Whether this stage draws the run's first PREFIX orbits only (the first stage)."""
        return stage() == 0

    def run(self):
        """The run this stage draws; for the time player's frames, the run drawn last (a
        frame only indexes a run: computed on the event loop, the whole run would hold
        every session for half a second, and until the second stage it is not computed)."""
        if getattr(_LEVEL, "player", False) and self._run_drawn is not None:
            return self._run_drawn
        r = compute.lumped(self.inputs(), self.PREFIX if self._prefix() else None)
        if stage() is not None:
            self._run_computed = r  # (a stage's plots all draw the one run)
        return r

    def _apply(self, result) -> None:
        """Push a stage's results; its run is the player's from now on (not from when it
        was computed: a frame never shows a run the other plots do not)."""
        super()._apply(result)
        self._run_drawn = self._run_computed

    def ahead(self, inputs: Inputs) -> list:
        """The runs at half and at twice the beads that the third stage reads, computed
        beside the second stage's whole run."""
        return compute.lumped_ahead(inputs)

    def _orbits(self, r):
        """The run's samples in orbits [-]; while the first stage draws its beginning, with
        a last one at the run's end (its values NaN: nothing is drawn there), so that the
        axes span the whole run from the first paint on."""
        x = r.theta / (2 * np.pi)
        return np.append(x, self.inputs().orbits) if self._prefix() else x

    def _values(self, y):
        """A run's samples ``y`` against :meth:`_orbits`."""
        return np.append(y, np.nan) if self._prefix() else y

    def angle(self, j: int):
        inputs = self.inputs()
        r = self.run()
        curves = {m: compute.history(inputs, m) for m in inputs.models}
        curves["lumped"] = (self._orbits(r), self._values(r.alpha1 * compute.DEG),
                            self._values(r.alpha2 * compute.DEG))
        return plots.history(curves, j, self._title(plots.ANGLES[j][1].split(" [")[0]))

    def _title(self, what: str) -> str:
        i = self.inputs()
        orbits = (f"{self.PREFIX:g} of {i.orbits} orbits (the rest computing)"
                  if self._prefix() else f"{i.orbits} orbits")
        return (f"{what}: lumped tether ({i.beads} beads per link, E = {i.youngs_modulus:g} "
                f"GPa, {i.tether_density:g} kg/m³) and " + plots.caption(
                    i, orbits, f"{'with' if i.drag else 'no'} drag"))

    def roll(self):
        r = self.run()
        return plots.series(self._orbits(r), {
            "β₁": (self._values(r.beta1 * compute.DEG), plots.COLORS["lumped"]),
            "β₂": (self._values(r.beta2 * compute.DEG), plots.COLORS["note"])},
            plots.ORBITS, ("beta", "β, out of plane [deg]"), self._title("roll β"))

    def stretch(self):
        r = self.run()
        return plots.series(self._orbits(r), {
            "link 1": (self._values(r.stretch1), plots.COLORS["lumped"]),
            "link 2": (self._values(r.stretch2), plots.COLORS["note"])},
                            plots.ORBITS, ("stretch", "stretch [m]"), self._title("stretch"))

    def tension(self):
        r = self.run()
        return plots.series(self._orbits(r), {
            "top of link 1": (self._values(r.tension1), plots.COLORS["lumped"]),
            "top of link 2": (self._values(r.tension2), plots.COLORS["note"])},
            "orbits", "tension [N]")

    def along(self):
        r = self.run()
        ch = r.chain
        depth = (np.cumsum(ch.rest) - ch.rest / 2) * ch.length_unit / 1e3
        return plots.series(depth, {"least": (r.tension.min(axis=0), plots.COLORS["note"]),
                                    "greatest": (r.tension.max(axis=0),
                                                 plots.COLORS["lumped"])},
                            ("depth", "segment midpoint, along the unstretched tether [km]"),
                            ("tension", "tension [N]"), self._title("tension along the tether"))

    def _frame(self, r) -> int:
        return round(self.player.value / self.FRAMES * (len(r.t) - 1))

    def chain(self, axis: int):
        r = self.run()
        P = r.positions[self._frame(r)]
        probes = [q + 1 for q in r.chain.probes]  # (the orbiter is row 0)
        label = {1: ("along", "along-track [m] (in the orbit plane)"),
                 2: ("across", "cross-track [m] (across it)")}
        return plots.chain(P[:, axis], P[:, 0] / 1e3, probes, label[axis])

    def ladder(self):
        md, rigid = compute.lumped_modes(self.inputs())
        return plots.ladder(md.omega, md.kind, rigid)

    def table(self) -> str:
        """The lumped run's figures with their resolution, the steady state's and the
        slowest modes; what is still to come says so (the first stage: the modes alone,
        the second: the resolution of the run's figures to come)."""
        inputs = self.inputs()
        early = stage() in (0, 1)
        return plots.lumped_table(
            None if stage() == 0 else self.run(), inputs.mission(),
            compute.lumped_modes(inputs)[0],
            None if stage() == 0 else compute.lumped_steady(inputs),
            None if early else compute.lumped_resolution(inputs))

    def caption(self) -> str:
        r = self.run()
        i = self._frame(r)
        return (f"Chain at t = {r.t[i] / 60:.1f} min (orbit {r.theta[i] / (2 * np.pi):.2f}); "
                "the axes are not to the same scale.")

    @staticmethod
    def _drawn(plot, stages: int = 2):
        """``plot`` as the first ``stages`` stages draw it; in a later one :data:`app.live.KEEP`
        (the plot stays as drawn: the third stage changes the table alone)."""
        return lambda: KEEP if (stage() or 0) >= stages else plot()

    def _animate(self, *_) -> None:
        with _thread_values(player=True):
            for item in self._frames:
                item.show(item.compute())

    def build(self):
        self._run_drawn = self._run_computed = None  # (run())
        self.player = pn.widgets.Player(start=0, end=self.FRAMES, value=self.FRAMES,
                                        interval=150, loop_policy="loop", width=360,
                                        label="time (the chain drawn below)")
        start = len(self._items)
        drawn = self._drawn
        chains = pn.Row(self.live(drawn(lambda: self.chain(1)), "fixed", export=False),
                        self.live(drawn(lambda: self.chain(2)), "fixed", export=False))
        caption = self.live_text(drawn(self.caption))
        self._frames = self._items[start:]
        self.player.param.watch(self._animate, "value")
        return pn.Column(
            self.live_text(self.table), self.live(drawn(lambda: self.angle(1))),
            self.live(drawn(lambda: self.angle(2))), self.live(drawn(self.roll)),
            self.live(drawn(self.stretch)), self.live(drawn(self.tension)),
            self.live(drawn(self.along)), self.player, caption, chains,
            self.live(drawn(self.ladder, 1), export=False), sizing_mode="stretch_width")


class DesignView(View):
    """Designs that meet the requirements (:mod:`tethermodel.selection`): the region over
    two design dimensions, each design coloured by the requirement that binds it, with the
    bisected boundary; the Pareto front of the feasible designs; the recommended design with
    its margins, and a button that opens it in every other view (and in the URL)."""

    data = compute.DESIGN + ("design_axes",)
    heavy = True  # the coarse search: about a second for new requirements
    levels = (compute.COARSE, compute.MEDIUM, compute.FINE)
    title, figure = "Design", "design"

    def computed(self) -> tuple[int, object]:
        """(the level drawn, the verdicts): this stage's, or in a redraw a finer one cached
        already (a change of the axes drawn draws no coarser search than the one drawn)."""
        return compute.design_drawn(self.inputs(), level=level(), finer=stage() is not None)

    def _grid(self, ds) -> str:
        counts = " x ".join(str(ds.sizes[n]) for n in ds.peak1.dims)
        es = json.loads(ds.attrs["eccentricities"])
        return (f"{counts} designs, {len(es)} e up to {max(es):g}, {ds.attrs['orbits']} "
                f"orbits, {ds.attrs['model']} model")

    def region(self):
        lv, ds = self.computed()
        a, b = self.inputs().design_axes.split(",")
        third = next(n for n in ds.peak1.dims if n not in (a, b))
        rec = json.loads(ds.attrs["recommended"])
        dims = list(ds.peak1.dims)
        values = ds[third].values
        held = rec["point"][dims.index(third)] if rec else values[len(values) // 2]
        sub = ds[["feasible", "binding"]].sel({third: held}).transpose(a, b)
        x, y = np.meshgrid(sub[a].values, sub[b].values, indexing="ij")
        verdict = np.where(sub.feasible.values, "feasible", sub.binding.values)
        on = (np.isclose(ds[f"boundary_{third}"].values, held)
              & np.isin(ds.boundary_axis.values, (a, b)))
        boundary = (ds[f"boundary_{a}"].values[on], ds[f"boundary_{b}"].values[on])
        point = (rec["point"][dims.index(a)], rec["point"][dims.index(b)]) if rec else None
        scale, _ = plots.DESIGN_DIMS[third]
        unit = " km" if third == "probe_altitude" else ""
        title = f"Design region at {third} = {held * scale:g}{unit}: {self._grid(ds)}"
        return plots.design_region(x.ravel(), y.ravel(), verdict.ravel(), (a, b), boundary,
                                   point, title, compute.DESIGN_LEVELS[lv][3])

    def front(self):
        ds = self.computed()[1]
        rec = json.loads(ds.attrs["recommended"])
        point = (rec["outputs"]["altitude"], rec["outputs"]["delta_v"]) if rec else None
        return plots.design_front(ds.altitude.values.ravel(), ds.delta_v.values.ravel(),
                                  ds.feasible.values.ravel(), ds.pareto.values.ravel(), point,
                                  f"Pareto front of the feasible designs: {self._grid(ds)}")

    def table(self) -> str:
        ds = self.computed()[1]
        self._recommended = json.loads(ds.attrs["recommended"])
        return plots.design_table(self._recommended, json.loads(ds.attrs["requirements"]),
                                  int(ds.feasible.sum()), int(ds.feasible.size))

    def _open(self, *_) -> None:
        """Set the recommended design's mass ratio, length ratio, altitude and e_max in
        every view (the URL follows the state)."""
        rec = getattr(self, "_recommended", None)
        if rec:
            self.state.param.update(eps_m=round(rec["eps_m"], 4), eps_L=round(rec["eps_L"], 4),
                                    probe_altitude=round(rec["probe_altitude"], 3),
                                    e=self.state.e_max)

    def build(self):
        button = pn.widgets.Button(label="Open the recommended design in every view",
                                   color="primary",
                                   description="Set the mass ratio, length ratio, lower "
                                               "probe altitude and e = e_max of the "
                                               "recommended design in every tab and the URL")
        button.on_click(self._open)
        return pn.Column(self.live_text(self.table), button, self.live(self.region),
                         self.live(self.front), sizing_mode="stretch_width")


# the tabs, in order; the exported figures are those of the views that name one
VIEWS = (HistoryView, ModesView, BifurcationView, MapView, DragView, LumpedView, DesignView)
FIGURES = {cls.figure: cls for cls in VIEWS if cls.figure}
