"""Thin renderers: each view turns model results from :mod:`app.compute` into plots.

A slider release redraws a view's plots in place (:class:`app.live.LivePlot`), so it only
sends new data to the browser; a change of which curves exist (the ``structure``
parameters: models, overlays) rebuilds the view.
"""

from __future__ import annotations

import io
import threading
from contextlib import nullcontext

import numpy as np
import panel as pn
import param

from . import compute, plots
from .live import LivePlot, LiveText, text_div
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


# the resolution of the work in this thread: a view's first stage computes coarse results
# (coarse() is True) in a worker thread while the document's thread may build at full
# resolution
_LEVEL = threading.local()


def coarse() -> bool:
    """Whether the current thread computes a view's coarse first stage."""
    return getattr(_LEVEL, "coarse", False)


class View(pn.viewable.Viewer):
    """Base: ``build`` makes the view for the current ``structure`` values; its plots and
    texts (:meth:`live`, :meth:`live_text`) are redrawn when one of its ``data`` parameters
    changes while the view is ``visible`` (a view in a hidden tab is not redrawn, and
    catches up when shown). A redraw computes off the event loop (:mod:`app.work`) and
    pushes the results in place; a view with ``refines`` first paints a coarse result
    (:func:`coarse` is True while it computes) and then the full one."""

    state = param.ClassSelector(class_=DashboardState)
    session = param.ClassSelector(class_=Session, default=None,
                                  doc="Where redraws compute (default: in the caller)")
    visible = param.Boolean(True, doc="Whether the view is on screen (set by the tabs)")
    structure: tuple = ()
    data: tuple = ()
    refines = False
    title = ""  # the tab's title
    figure: str | None = None  # the view's name as an exported figure (app.report.figure)
    columns = 1  # of the exported figure

    def __init__(self, **params):
        super().__init__(**params)
        if self.session is None:
            self.session = Session()
        self._items: list[LivePlot | LiveText] = []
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
        items = list(self._items)
        return [items, [item.compute() for item in items]]

    def _compute_coarse(self) -> list:
        _LEVEL.coarse = True
        try:
            return self._compute()
        finally:
            _LEVEL.coarse = False

    def _redraw(self) -> None:
        """Compute every plot and text off the loop and push them."""
        self._stale = False
        stages = (self._compute_coarse, self._compute) if self.refines else (self._compute,)
        self.session.run(id(self), stages, self._apply)

    def _apply(self, result) -> None:
        """Push computed plots and texts, the changes sent to the browser as one message
        (measured: the browser applies and paints them in 0.11-0.13 s instead of
        0.17-0.21 s). A push changes no model references, so Bokeh does not recompute the
        document's model graph. Results for the items of an earlier build are dropped."""
        if isinstance(result, Exception):
            result = [list(self._items), [result] * len(self._items)]
        items, values = result
        if items != self._items:
            return
        doc = pn.state.curdoc
        # a first paint attaches new figures: Bokeh then recomputes the document's model
        # graph once, not once per figure (per figure it took a third of a tab's first paint)
        with pn.io.hold(), (doc.models.freeze() if doc is not None else nullcontext()):
            for item, value in zip(items, values, strict=True):
                item.show(value)

    def _build(self, **_):
        self._items = []  # the plots of an earlier build are gone
        view = self.build()
        # the plots are drawn as a redraw draws them: computed off the loop, a coarse
        # result first, then rendered on the session's document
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

    def live(self, plot, sizing_mode: str = "stretch_width") -> pn.pane.Bokeh:
        """``plot()`` (an :class:`app.plots.Plot`) drawn and redrawn in place when a data
        parameter changes. A plot of fixed size needs ``sizing_mode="fixed"``: in a
        stretching pane, each redraw first stretched it and then set it back (two layouts
        in the browser)."""
        drawn = LivePlot(plot, sizing_mode)
        self._items.append(drawn)
        return drawn.pane

    def live_text(self, text) -> pn.Column:
        """Markdown from ``text()``, redrawn with the plots."""
        shown = LiveText(text)
        self._items.append(shown)
        return shown.pane

    def build(self):  # pragma: no cover - abstract
        raise NotImplementedError

    def figures(self) -> list:
        """The view's plots (:class:`app.plots.Plot`), as the exported figure shows them."""
        raise NotImplementedError  # pragma: no cover - views without a figure


class HistoryView(View):
    """alpha1, alpha2 and delta alpha over the chosen orbits for each model and overlay."""

    structure = ("models", "overlays")
    data = compute.HISTORY
    title, figure = "Time histories", "history"

    def curves(self) -> dict:
        """Numerical curves: name -> (orbits, alpha1 [deg], alpha2 [deg])."""
        inputs = self.state.inputs()
        out = {model: compute.history(inputs, model) for model in inputs.models}
        if "eq5" in inputs.overlays:
            out["eq5"] = compute.history(inputs, "note-linear")
        return out

    def approximations(self) -> dict:
        inputs = self.state.inputs()
        return {name: compute.approx(inputs, name) for name in inputs.overlays
                if name != "eq5"}

    def angle(self, j: int):
        curves = dict(self.curves())
        curves.update({n: v[:3] for n, v in self.approximations().items()})
        return plots.history(curves, j)

    def errors(self) -> str:
        rows = [f"| {LABELS[n]} | {100 * err['rel1']:.1f}% | {100 * err['rel2']:.1f}% |"
                for n, (_, _, _, err) in self.approximations().items() if err]
        if not rows:
            return ""
        return ("Approximation error vs. Eq. (5) numerics (from rest, no drag), max |error| / "
                "max |alpha|:\n\n| approximation | alpha1 | alpha2 |\n|---|---|---|\n"
                + "\n".join(rows))

    def figures(self) -> list:
        return [self.angle(j) for j in (1, 2, 3)]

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
        return compute.modes_rows(self.state.inputs())

    def table(self) -> str:
        return plots.modes_table(self.rows())

    def omegas(self):
        grid, curves = compute.omega_curves(self.state.inputs())
        return plots.omegas(grid, curves, self.state.eps_L, self.rows())

    def figures(self) -> list:
        return [plots.mode_chain(self.rows(), 0), plots.mode_chain(self.rows(), 1),
                self.omegas()]

    def build(self):
        return pn.Column(self.live_text(self.table),
                         pn.Row(self.live(lambda: plots.mode_chain(self.rows(), 0), "fixed"),
                                self.live(lambda: plots.mode_chain(self.rows(), 1), "fixed")),
                         self.live(self.omegas), sizing_mode="stretch_width")


class BifurcationView(View):
    """Perigee samples vs e with and without drag (the Note's Fig. 1)."""

    structure = ("models",)
    data = tuple(n for n in compute.BIFURCATION if n != "models")
    refines = True
    title, figure = "Bifurcation (Fig. 1)", "fig1"

    def computed(self):
        inputs = self.state.inputs()
        # coarse(): a tenth of the work (compute.BIFURCATION_E_COARSE)
        return inputs.model, compute.bifurcation(inputs, coarse=coarse())

    def angle(self, j: int):
        model, data = self.computed()
        title = f"Fig. 1, {model} model, zero initial conditions" if j == 0 else ""
        return plots.bifurcation(data, j, self.state.e, title)

    def figures(self) -> list:
        return [self.angle(0), self.angle(1)]

    def build(self):
        return pn.Column(self.live(lambda: self.angle(0)), self.live(lambda: self.angle(1)),
                         sizing_mode="stretch_width")

    def csv(self) -> io.StringIO:
        """Perigee samples as CSV."""
        model, data = self.computed()
        buf = io.StringIO()
        buf.write("model,drag,e,perigee,alpha1,alpha2,dalpha1,dalpha2,irregular\n")
        for drag, (es, st, bad) in data.items():
            for i, e in enumerate(es):
                for k, y in enumerate(st[i]):
                    buf.write(f"{model},{int(drag)},{e:.6g},{k},{y[0]:.9g},{y[1]:.9g},"
                              f"{y[2]:.9g},{y[3]:.9g},{int(bad[i])}\n")
        buf.seek(0)
        return buf


class MapView(View):
    """Max pitch amplitude of the lower link over (eps_m, eps_L) (the Note's Fig. 2)."""

    structure = ("models",)
    data = ("eps_m", "eps_L") + tuple(n for n in compute.MAP if n != "models")
    # (eps_m, eps_L: the current-point marker)
    refines = True
    title, figure = "Parameter map (Fig. 2)", "fig2"

    def computed(self):
        return compute.parameter_map(self.state.inputs(), coarse=coarse())

    def plot(self):
        xs, ys, amax, _ = self.computed()
        s = self.state
        return plots.parameter_map(xs, ys, amax, s.inputs().model, "", (s.eps_m, s.eps_L))

    def caption(self) -> str:
        s = self.state
        tumbled = int(self.computed()[3].sum())
        return (f"**{s.inputs().model} model, e = {s.e:g}, {'with' if s.drag else 'no'} drag**"
                f" (max over {compute.MAP_ORBITS} orbits from rest; {tumbled} tumbled cells left"
                " blank)")

    def figures(self) -> list:
        return [self.plot()]

    def build(self):
        return pn.Column(self.live_text(self.caption), self.live(self.plot),
                         sizing_mode="stretch_width")


class DragView(View):
    """Density profile, probe altitudes and the steady drag pitch."""

    data = compute.DRAG
    title = "Drag"

    def summary(self):
        return compute.drag_summary(self.state.inputs())

    def plot(self):
        h, rho, alts, *_ = self.summary()
        return plots.density(h, rho, alts)

    def table(self) -> str:
        return plots.drag_table(self.summary())

    def build(self):
        return pn.Column(self.live(self.plot), self.live_text(self.table),
                         sizing_mode="stretch_width")


class LumpedView(View):
    """Beyond the Note: the lumped-mass tether (mass, elasticity, 3-D, rotating air;
    :mod:`tethermodel.lumped`) beside the chosen rigid models, its chain animated by a
    time player, and its frequency ladder."""

    structure = ("models",)
    data = compute.LUMPED
    title = "Beyond the Note"
    figure = "lumped"
    FRAMES = 200  # positions of the time player

    def run(self):
        return compute.lumped(self.state.inputs())

    def _orbits(self, r):
        return r.theta / (2 * np.pi)

    def angle(self, j: int):
        inputs = self.state.inputs()
        r = self.run()
        curves = {m: compute.history(inputs, m) for m in inputs.models}
        curves["lumped"] = (self._orbits(r), r.alpha1 * compute.DEG, r.alpha2 * compute.DEG)
        return plots.history(curves, j)

    def roll(self):
        r = self.run()
        return plots.series(self._orbits(r), {
            "beta1": (r.beta1 * compute.DEG, plots.COLORS["lumped"]),
            "beta2": (r.beta2 * compute.DEG, plots.COLORS["note"])},
            "orbits", "beta, out of plane [deg]")

    def stretch(self):
        r = self.run()
        return plots.series(self._orbits(r), {"link 1": (r.stretch1, plots.COLORS["lumped"]),
                                              "link 2": (r.stretch2, plots.COLORS["note"])},
                            "orbits", "stretch [m]")

    def tension(self):
        r = self.run()
        return plots.series(self._orbits(r), {
            "top of link 1": (r.tension1, plots.COLORS["lumped"]),
            "top of link 2": (r.tension2, plots.COLORS["note"])}, "orbits", "tension [N]")

    def along(self):
        r = self.run()
        ch = r.chain
        depth = (np.cumsum(ch.rest) - ch.rest / 2) * ch.length_unit / 1e3
        return plots.series(depth, {"least": (r.tension.min(axis=0), plots.COLORS["note"]),
                                    "greatest": (r.tension.max(axis=0),
                                                 plots.COLORS["lumped"])},
                            "segment midpoint, along the unstretched tether [km]", "tension [N]",
                            "tension along the tether over the run")

    def _frame(self, r) -> int:
        return round(self.player.value / self.FRAMES * (len(r.t) - 1))

    def chain(self, axis: int):
        r = self.run()
        P = r.positions[self._frame(r)]
        probes = [q + 1 for q in r.chain.probes]  # (the orbiter is row 0)
        label = {1: "along-track [m] (in the orbit plane)", 2: "cross-track [m] (across it)"}
        return plots.chain(P[:, axis], P[:, 0] / 1e3, probes, label[axis])

    def ladder(self):
        md, rigid = compute.lumped_modes(self.state.inputs())
        return plots.ladder(md.omega, md.kind, rigid)

    def table(self) -> str:
        return plots.lumped_table(self.run(), compute.lumped_modes(self.state.inputs())[0])

    def caption(self) -> str:
        r = self.run()
        i = self._frame(r)
        return (f"Chain at t = {r.t[i] / 60:.1f} min (orbit {r.theta[i] / (2 * np.pi):.2f}); "
                "the axes are not to the same scale.")

    def figures(self) -> list:
        return [self.angle(1), self.angle(2), self.roll(), self.stretch(), self.tension(),
                self.along()]

    def _animate(self, *_) -> None:
        for item in self._frames:
            item.show(item.compute())

    def build(self):
        self.player = pn.widgets.Player(start=0, end=self.FRAMES, value=self.FRAMES,
                                        interval=150, loop_policy="loop", width=360,
                                        label="time (the chain drawn below)")
        start = len(self._items)
        chains = pn.Row(self.live(lambda: self.chain(1), "fixed"),
                        self.live(lambda: self.chain(2), "fixed"))
        caption = self.live_text(self.caption)
        self._frames = self._items[start:]
        self.player.param.watch(self._animate, "value")
        return pn.Column(
            self.live_text(self.table), self.live(lambda: self.angle(1)),
            self.live(lambda: self.angle(2)), self.live(self.roll), self.live(self.stretch),
            self.live(self.tension), self.live(self.along), self.player, caption, chains,
            self.live(self.ladder), sizing_mode="stretch_width")


# the tabs, in order; the exported figures are those of the views that name one
VIEWS = (HistoryView, ModesView, BifurcationView, MapView, DragView, LumpedView)
FIGURES = {cls.figure: cls for cls in VIEWS if cls.figure}
