"""Thin renderers: each view turns model results from :mod:`app.compute` into plots.

Plots are HoloViews DynamicMaps fed by a ``Params`` stream on the state, so a slider
release only sends new data to the browser; a change of which curves exist (the
``structure`` parameters: models, overlays) rebuilds the view.
"""

from __future__ import annotations

import io

import holoviews as hv
import holoviews.plotting.bokeh  # noqa: F401 - registers the bokeh renderer
import numpy as np
import panel as pn
import param

from tethermodel.linear import resonance_eps_L

from . import compute
from .state import DashboardState

COLORS = {"note": "#d62728", "tidal": "#1f77b4", "exact": "#2ca02c", "eq5": "#9467bd",
          "eq12": "#8c564b", "eq13": "#e377c2", "eq13-D12": "#7f7f7f", "corrected": "#ff7f0e",
          "Note (8)": "#000000"}
LABELS = {"eq5": "Eq. (5) numerics", "eq12": "Eq. (12)", "eq13": "Eq. (13) printed",
          "eq13-D12": "Eq. (13) D12 fix", "corrected": "corrected O(e, eps_L)"}
PHYS = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude")


def _guard(render):
    """Run a renderer; show a message instead of failing the session."""
    def wrapped(*args, **kwargs):
        try:
            return render(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - a view must never break the session
            return pn.pane.Alert(f"Could not compute this view: {exc}", alert_type="warning")
    return wrapped


def _text(render):
    """Like :func:`_guard` for Markdown text."""
    def wrapped(*args, **kwargs):
        try:
            return render()
        except Exception as exc:  # noqa: BLE001
            return f"**Could not compute this view:** {exc}"
    return wrapped


class View(pn.viewable.Viewer):
    """Base: ``build`` makes the view for the current ``structure`` values; its plots are
    :meth:`live` DynamicMaps that follow the ``data`` parameters while ``visible`` (a view
    in a hidden tab keeps its last plots and catches up when shown)."""

    state = param.ClassSelector(class_=DashboardState)
    visible = param.Boolean(True, doc="Whether the view is on screen (set by the tabs)")
    structure: tuple = ()
    data: tuple = ()

    def __init__(self, **params):
        super().__init__(**params)
        self._streams: list = []
        self._stale = False
        self.param.watch(self._shown, "visible")

    def _shown(self, event) -> None:
        if event.new and self._stale:
            self._stale = False
            for stream in self._streams:
                stream.event()

    def __panel__(self):
        deps = {n: self.state.param[n] for n in self.structure}
        return pn.panel(pn.bind(_guard(lambda **_: self.build()), **deps), lazy=True,
                        loading_indicator=True, sizing_mode="stretch_width")

    def live(self, element) -> pn.pane.HoloViews:
        """A plot of ``element()`` redrawn in place when a data parameter changes."""
        last = []

        def callback(**_):
            if last and not self.visible:
                self._stale = True
                return last[0]
            last[:] = [element()]
            return last[0]

        stream = hv.streams.Params(self.state, list(self.data))
        self._streams.append(stream)
        return pn.pane.HoloViews(hv.DynamicMap(callback, streams=[stream]),
                                 sizing_mode="stretch_width")

    def live_text(self, text) -> pn.pane.Markdown:
        """Markdown from ``text()``, recomputed when a data parameter changes."""
        deps = {n: self.state.param[n] for n in self.data}
        return pn.pane.Markdown(pn.bind(_text(text), **deps), sizing_mode="stretch_width")

    def build(self):  # pragma: no cover - abstract
        raise NotImplementedError


class HistoryView(View):
    """alpha1, alpha2 and delta alpha over the chosen orbits for each model and overlay."""

    structure = ("models", "overlays")
    data = PHYS + ("drag", "orbits", "alpha1_0", "alpha2_0")

    def phys(self):
        s = self.state
        return (s.eps_m, s.eps_L, s.e, s.H, s.atmosphere, s.probe_altitude)

    def curves(self) -> dict:
        """Numerical curves: name -> (orbits, alpha1 [deg], alpha2 [deg])."""
        s = self.state
        out = {}
        for model in s.models:
            out[model] = compute.history(model, *self.phys(), s.drag, s.orbits, s.alpha1_0,
                                         s.alpha2_0)
        if "eq5" in s.overlays:
            out["eq5"] = compute.history("note-linear", *self.phys(), s.drag, s.orbits,
                                         s.alpha1_0, s.alpha2_0)
        return out

    def approximations(self) -> dict:
        s = self.state
        return {name: compute.approx(name, s.eps_m, s.eps_L, s.e, s.orbits)
                for name in s.overlays if name != "eq5"}

    def angle(self, j: int, label: str):
        curves = dict(self.curves())
        curves.update({n: v[:3] for n, v in self.approximations().items()})
        items = []
        for name, (t, a1, a2) in curves.items():
            y = {1: a1, 2: a2, 3: a1 - a2}[j]
            items.append(hv.Curve((t, y), "orbits", label, label=LABELS.get(name, name)).opts(
                color=COLORS[name], line_dash="dashed" if name in LABELS else "solid"))
        return hv.Overlay(items).opts(height=220, responsive=True, legend_position="right",
                                      show_grid=True, framewise=True)

    def errors(self) -> str:
        rows = [f"| {LABELS[n]} | {100 * err['rel1']:.1f}% | {100 * err['rel2']:.1f}% |"
                for n, (_, _, _, err) in self.approximations().items() if err]
        if not rows:
            return ""
        return ("Approximation error vs. Eq. (5) numerics (from rest, no drag), max |error| / "
                "max |alpha|:\n\n| approximation | alpha1 | alpha2 |\n|---|---|---|\n"
                + "\n".join(rows))

    def build(self):
        plots = [self.live(lambda j=j, lab=lab: self.angle(j, lab))
                 for j, lab in ((1, "alpha1 [deg]"), (2, "alpha2 [deg]"),
                                (3, "alpha1 - alpha2 [deg]"))]
        return pn.Column(*plots, self.live_text(self.errors), sizing_mode="stretch_width")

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

    data = ("eps_m", "eps_L", "probe_altitude")

    def rows(self):
        s = self.state
        return compute.modes_rows(s.eps_m, s.eps_L, s.params().lam)

    def table(self) -> str:
        return ("| model | omega1 [n] | omega2 [n] | alpha2/alpha1 mode 1 | mode 2 |\n"
                "|---|---|---|---|---|\n"
                + "\n".join(f"| {r[0]} | {r[1]:.4f} | {r[2]:.4f} | {r[3]:.3f} | {r[4]:.2f} |"
                            for r in self.rows()))

    def chain(self, j: int):
        items = []
        for r in self.rows()[:3]:
            a1, a2 = 1.0, r[3 + j]
            scale = 0.3 / max(abs(a1), abs(a2))
            a1, a2 = a1 * scale, a2 * scale
            L2 = 0.25  # lower link drawn at 0.25 L1: not to scale
            x = [0, -np.sin(a1), -np.sin(a1) - L2 * np.sin(a2)]
            y = [0, -np.cos(a1), -np.cos(a1) - L2 * np.cos(a2)]
            items.append(hv.Curve((x, y), "along-track [L1]", "radial [L1]", label=r[0])
                         .opts(color=COLORS[r[0]]))
            items.append(hv.Scatter((x, y)).opts(color=COLORS[r[0]], size=8))
        return hv.Overlay(items).opts(title=f"mode {j + 1} (L2 not to scale)", height=300,
                                      width=260, show_legend=j == 1, xlim=(-0.45, 0.45),
                                      ylim=(-1.3, 0.05))

    def omegas(self):
        s = self.state
        grid, curves = compute.omega_curves(s.eps_m, s.params().lam)
        items = []
        for name, (w1, w2) in curves.items():
            dash = "dashed" if name.startswith("Note") else "solid"
            items += [hv.Curve((grid, w), "eps_L", "omega [n]", label=name)
                      .opts(color=COLORS[name], line_dash=dash) for w in (w1, w2)]
        now = [(s.eps_L, r[k]) for r in self.rows()[:3] for k in (1, 2)]
        items.append(hv.Scatter(now, label="current").opts(color="black", size=8))
        return hv.Overlay(items).opts(logx=True, logy=True, height=300, responsive=True,
                                      show_grid=True, legend_position="right", framewise=True)

    def build(self):
        return pn.Column(self.live_text(self.table),
                         pn.Row(self.live(lambda: self.chain(0)),
                                self.live(lambda: self.chain(1))),
                         self.live(self.omegas), sizing_mode="stretch_width")


class BifurcationView(View):
    """Perigee samples vs e with and without drag (the Note's Fig. 1)."""

    structure = ("models",)
    data = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude", "strobe_orbits")

    def computed(self):
        s = self.state
        model = s.models[0] if s.models else "note"
        emax = compute.e_max(s.e)
        return model, compute.bifurcation(model, s.eps_m, s.eps_L, s.H, s.atmosphere,
                                          s.probe_altitude, s.strobe_orbits, emax)

    def angle(self, j: int, label: str):
        s = self.state
        model, data = self.computed()
        items = []
        for drag, (es, st, bad) in data.items():
            ee = np.repeat(es, st.shape[1])
            yy = st[:, :, j].ravel() * compute.DEG
            b = np.repeat(bad, st.shape[1])
            ok = ~b & np.isfinite(yy)
            irr = b & np.isfinite(yy) & (np.abs(yy) < 90)
            name = "with drag" if drag else "no drag"
            items.append(hv.Scatter((ee[ok], yy[ok]), "e", label, label=name).opts(
                color="#d62728" if drag else "#1f77b4", size=2))
            items.append(hv.Scatter((ee[irr], yy[irr]), "e", label,
                                    label=f"{name}: chaotic / tumbled").opts(
                color="#aaaaaa" if drag else "#555555", marker="x", size=3))
        items.append(hv.VLine(s.e).opts(color="black", line_dash="dotted"))
        title = f"{model} model, zero initial conditions" if j == 0 else ""
        return hv.Overlay(items).opts(height=260, responsive=True, show_grid=True, title=title,
                                      legend_position="right", framewise=True)

    def build(self):
        return pn.Column(self.live(lambda: self.angle(0, "alpha1 at perigee [deg]")),
                         self.live(lambda: self.angle(1, "alpha2 at perigee [deg]")),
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
    data = ("eps_m", "eps_L", "e", "H", "atmosphere", "probe_altitude", "drag")

    def plot(self):
        s = self.state
        model = s.models[0] if s.models else "note"
        xs, ys, amax, tumbled = compute.parameter_map(model, s.e, s.H, s.atmosphere,
                                                      s.probe_altitude, s.drag)
        items = [hv.QuadMesh((xs, ys, amax), ["eps_m", "eps_L"], "max |alpha2| [deg]").opts(
            cmap="viridis", colorbar=True, tools=["hover"], framewise=True)]
        if model == "note":
            em = np.linspace(0.2, 1.0, 50)
            items.append(hv.Curve((em, [resonance_eps_L(x) for x in em]), "eps_m", "eps_L",
                                  label="resonance omega1 = 1 (exact, D14)")
                         .opts(color="white", line_width=2))
            items.append(hv.Curve((em, [resonance_eps_L(x, order="first") for x in em]),
                                  "eps_m", "eps_L", label="resonance, Note's first order")
                         .opts(color="white", line_dash="dashed"))
        items.append(hv.Scatter([(s.eps_m, s.eps_L)], "eps_m", "eps_L", label="current").opts(
            color="red", size=10, marker="x"))
        title = (f"{model} model, e = {s.e:g}, {'with' if s.drag else 'no'} drag, "
                 f"{int(tumbled.sum())} tumbled cells blank")
        return hv.Overlay(items).opts(height=380, responsive=True, title=title,
                                      ylim=(0.01, 0.3), xlim=(0.2, 1.0),
                                      legend_position="bottom_right")

    def build(self):
        return self.live(self.plot)


class DragView(View):
    """Density profile, probe altitudes and the steady drag pitch."""

    data = ("eps_m", "eps_L", "H", "atmosphere", "probe_altitude")

    def summary(self):
        s = self.state
        return compute.drag_summary(s.eps_m, s.eps_L, s.H, s.atmosphere, s.probe_altitude)

    def plot(self):
        h, rho, alts, _, _, _ = self.summary()
        prof = hv.Curve((rho, h), "density [kg/m^3]", "altitude [km]", label="density")
        marks = [hv.HLine(a / 1e3).opts(color=c, line_dash="dashed")
                 for a, c in zip(alts, ("#1f77b4", "#d62728"), strict=True)]
        return hv.Overlay([prof, *marks]).opts(
            logx=True, height=320, responsive=True, show_grid=True, framewise=True,
            title="probe 1 (blue) and probe 2 (red) at perigee")

    def table(self) -> str:
        _, _, _, rows, ratios, H_local = self.summary()
        return ("Steady pitch on a circular orbit at this perigee "
                f"(local scale height {H_local / 1e3:.1f} km):\n\n"
                "| model | small-angle alpha1 | alpha2 | nonlinear alpha1 | alpha2 |\n"
                "|---|---|---|---|---|\n"
                + "\n".join(f"| {r[0]} | {r[1]:.2f} deg | {r[2]:.2f} deg | {r[3]:.2f} deg | "
                            f"{r[4]:.2f} deg |" for r in rows)
                + "\n\nRatio alpha2/alpha1: Note's printed formula "
                f"**{ratios['printed']:.3f}**, Note's model **{ratios['note']:.3f}**, "
                f"consistent physics **{ratios['consistent']:.3f}**.")

    def build(self):
        return pn.Column(self.live(self.plot), self.live_text(self.table),
                         sizing_mode="stretch_width")
