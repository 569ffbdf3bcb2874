"""The dashboard page: controls in the sidebar, views in tabs, state synced to the URL."""

from __future__ import annotations

import holoviews as hv
import panel as pn

from .report import report_bytes
from .state import QUERY, DashboardState
from .views import BifurcationView, DragView, HistoryView, MapView, ModesView

ALWAYS = ("eps_m", "eps_L", "e", "H")
REST = ("models", "drag", "atmosphere", "probe_altitude", "orbits", "overlays", "alpha1_0",
        "alpha2_0", "strobe_orbits")


class FloatSlider(pn.widgets.FloatSlider):
    """Panel's FloatSlider for a throttled control, with a browser change handled at once:
    Panel holds each change from the browser for ``_debounce`` = 50 ms to batch bursts, a
    tenth of the 0.5 s a release may take to redraw (docs/dashboard.md). The state follows
    ``value_throttled`` only, so a ``value`` change (each step of a drag, and the step before
    each release) computes nothing and does not flag the app busy: no spinner blinks while
    the user drags, and no busy bookkeeping delays the release (``_busy__ignore``)."""

    _debounce = 0
    _busy__ignore = ["value"]


class IntSlider(pn.widgets.IntSlider):
    """Panel's IntSlider for a throttled control (as :class:`FloatSlider`)."""

    _debounce = 0
    _busy__ignore = ["value"]


def controls(state: DashboardState) -> tuple[pn.viewable.Viewable, pn.viewable.Viewable]:
    """The always-visible sliders and the card with the other controls; numeric controls
    update the state on release only (value_throttled)."""
    throttled = {n: {"type": FloatSlider, "throttled": True}
                 for n in ("eps_m", "eps_L", "e", "H", "probe_altitude", "alpha1_0", "alpha2_0")}
    for n in ("eps_L", "e"):  # steps of 0.005 and 0.001 need three decimals
        throttled[n]["format"] = "0.000"
    throttled.update({n: {"type": IntSlider, "throttled": True}
                      for n in ("orbits", "strobe_orbits")})
    throttled["models"] = pn.widgets.CheckButtonGroup
    throttled["overlays"] = pn.widgets.CheckBoxGroup
    main = pn.Param(state.param, parameters=list(ALWAYS), widgets=throttled, show_name=False,
                    sizing_mode="stretch_width")
    rest = pn.Param(state.param, parameters=list(REST), widgets=throttled, show_name=False,
                    sizing_mode="stretch_width")
    return main, pn.Card(rest, title="More controls", collapsed=False)


# The header's busy spinner shows at once but turns only once the app has been busy for
# 0.5 s, the redraw target: a turning spinner cost headless chromium about 0.25 s of CPU per
# slider press, CPU that the server's redraw competes for on two cores (docs/dashboard.md)
BUSY_CSS = ":host(.loader.spin) div::after { animation-delay: 0.5s; }"


def create_app() -> pn.template.FastListTemplate:
    """Build one session's page (one DashboardState per session)."""
    hv.extension("bokeh")
    state = DashboardState()
    errors = []
    if pn.state.location is not None:
        errors = state.apply_query(dict(pn.state.location.query_params))
        pn.state.location.sync(state, QUERY, on_error=lambda refused: None)
    alert = pn.pane.Alert("\n\n".join(["**Ignored URL values:**", *errors]),
                          alert_type="danger", visible=bool(errors))
    history, bif = HistoryView(state=state), BifurcationView(state=state, visible=False)
    views = [history, ModesView(state=state, visible=False), bif,
             MapView(state=state, visible=False), DragView(state=state, visible=False)]
    downloads = pn.Row(
        pn.widgets.FileDownload(callback=history.csv, filename="time_histories.csv",
                                label="Time histories (CSV)", button_type="primary"),
        pn.widgets.FileDownload(callback=bif.csv, filename="perigee_samples.csv",
                                label="Perigee samples (CSV)", button_type="primary"),
        pn.widgets.FileDownload(callback=lambda: report_bytes(**state.report_values()),
                                filename="tether_review_report.html",
                                label="Review report (HTML)", button_type="success"))
    names = ("Time histories", "Eigenmodes", "Bifurcation (Fig. 1)", "Parameter map (Fig. 2)",
             "Drag")
    tabs = pn.Tabs(*zip(names, views, strict=True), dynamic=True, sizing_mode="stretch_width")

    def show(event) -> None:
        for i, view in enumerate(views):
            view.visible = i == event.new

    tabs.param.watch(show, "active")
    main, rest = controls(state)
    return pn.template.FastListTemplate(
        title="Dual-probe tether dynamics: the Note and consistent physics",
        sidebar=[alert, main, rest], main=[downloads, tabs], sidebar_width=360,
        busy_indicator=pn.indicators.LoadingSpinner(width=20, height=20, stylesheets=[BUSY_CSS]))
