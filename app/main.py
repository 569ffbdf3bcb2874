"""The dashboard page: controls in the sidebar, views in tabs, state synced to the URL."""

from __future__ import annotations

import asyncio
import html
import io
import urllib.parse

import panel as pn
import panel.io.location
import param
from bokeh.themes import Theme as BokehTheme
from panel.io.resources import LOCAL_DIST
from panel.theme.fast import FastDefaultTheme

from .collect import COLLECTOR
from .inputs import GROUPED, GROUPS
from .live import text_div
from .report import report_bytes
from .state import QUERY, DashboardState
from .studyview import Studies, StudyView
from .views import VIEWS, BifurcationView, HistoryView, MissionCard
from .work import Session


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
    throttled = {}
    for n, p in state.param.objects().items():  # by type: no slider computes while dragged
        if isinstance(p, param.Integer):
            throttled[n] = {"type": IntSlider, "throttled": True}
        elif isinstance(p, param.Number):
            throttled[n] = {"type": FloatSlider, "throttled": True}
            if p.step is not None and p.step < 0.01:  # steps of 0.005, 0.001: three decimals
                throttled[n]["format"] = "0.000"
    # the chosen models filled, the others outlined: their state shows at a glance
    throttled["models"] = {"type": pn.widgets.CheckButtonGroup, "color": "primary",
                           "variant": "outline"}
    throttled["overlays"] = pn.widgets.CheckBoxGroup
    main, *cards = (explained(state, pn.Param(
        state.param, parameters=list(names), widgets=throttled, show_name=False,
        sizing_mode="stretch_width"), names) for names in GROUPED.values())
    # the first card open, the others (the Beyond the Note and Design tabs' own) collapsed
    return main, pn.Column(*(pn.Card(card, title=GROUPS[g], collapsed=i > 0)
                             for i, (g, card) in enumerate(zip(list(GROUPS)[1:], cards,
                                                               strict=True))),
                           sizing_mode="stretch_width")

def explained(state: DashboardState, pane: pn.Param, names) -> pn.Column:
    """``pane``'s widgets (one per name of ``names``, in order), each showing its
    parameter's doc (symbol, meaning, range) on hover: as Panel's description where the
    widget has one (selects, button groups), else beside it as a tooltip icon (sliders,
    checkboxes have no description in Panel)."""
    widgets = list(pane.layout)
    if len(widgets) != len(names):  # pragma: no cover - Panel's layout of a Param pane
        raise RuntimeError("unexpected controls layout")
    rows = []
    for name, widget in zip(names, widgets, strict=True):
        doc = state.param[name].doc
        if "description" in widget.param:
            widget.description = doc
            rows.append(widget)
        else:
            rows.append(pn.Row(widget, pn.widgets.TooltipIcon(value=doc, margin=(22, 0, 0, 0)),
                               sizing_mode="stretch_width"))
    return pn.Column(*rows, sizing_mode="stretch_width")


ABOUT = """\
The Engineering Note "Dynamics of a Dual-Probe Tethered System" (two atmospheric probes on a
100 km tether below an orbiter) reproduced beside consistent physics: the Note's model, the
consistent (tidal) and the exact gravity gradient, drag from the exponential, USSA 1976 or
NRLMSIS air, and a lumped-mass 3-D tether that releases the Note's idealisations (tab
"Beyond the Note").

The printed Note has errors in its equations (D1-D16), each fixed and established by a
derivation or a test: [the errata table](errata) (docs/model.md Sec. 7). Every view states
its model; a link of this page (its URL) reopens the same view.
"""


def about() -> pn.Card:
    """The About pane: the Note, what is beside it, and the errata."""
    return pn.Card(pn.pane.Markdown(ABOUT, sizing_mode="stretch_width"), title="About",
                   collapsed=True, sizing_mode="stretch_width")


class QueryLocation(pn.io.location.Location):
    """Panel's Location with the URL query read by :meth:`DashboardState.apply_query` only.

    Panel parses every query value when the page is requested (``int()`` on any string of
    Unicode digits, ``ast.literal_eval`` on brackets), so ``?foo=%C2%B2`` or 5000 digits
    ended in HTTP 500 and ``?e=-----...`` in a traceback (issue 14). This Location is made
    for the session before Panel's, with only the path and the dashboard's own canonical
    query (:meth:`DashboardState.query`): whatever else the visitor's URL held, a server
    session id included, is not parsed and is replaced in the browser's address bar."""

    @property
    def query_params(self) -> dict:
        """The query as plain strings (the last value of a repeated name); never raises."""
        return dict(urllib.parse.parse_qsl(self.search[1:]))

    def _update_synced(self, event=None) -> None:
        """Nothing is synced through Panel (the app writes ``search`` itself)."""


def _location(state: DashboardState) -> list[str]:
    """Apply the session's URL query to ``state``, keep the browser's URL its canonical
    query, and return the messages about refused values."""
    doc = pn.state.curdoc
    request = doc.session_context.request if doc and doc.session_context else None
    errors = state.apply_query(request.arguments) if request is not None else []
    loc = QueryLocation(pathname="/", search=state.query())
    pn.state._locations[doc] = loc  # before Panel makes its own from the raw request

    def write(*_) -> None:
        if loc.search != state.query():
            loc.search = state.query()

    state.param.watch(write, list(QUERY))
    loc.param.watch(write, "search")  # the browser reports its URL: make it canonical
    return errors


# the page's fonts: the system's (the template's default font comes from Google's servers,
# which an air-gapped review room cannot reach: a browser test counts external requests)
SYSTEM_FONTS = "system-ui, -apple-system, 'Segoe UI', Roboto, 'Helvetica Neue', Arial, sans-serif"


class FastLight(FastDefaultTheme):
    """Panel's Fast light theme with one Bokeh theme for the process (:data:`BOKEH_THEME`).
    Panel's builds a new one at every read, and Bokeh re-themes a model unless it is given
    the very dictionaries it holds: each figure a first paint attached was themed twice on
    the event loop (by the pane, then by the document it joins), every model of it anew.
    With one theme, a figure themed where it is drawn (:meth:`app.live.LivePlot.drawn`, in
    a worker thread) is left as it is by both (docs/dashboard.md)."""

    @property
    def bokeh_theme(self) -> BokehTheme:
        return BOKEH_THEME


BOKEH_THEME = BokehTheme(json=FastDefaultTheme().style.create_bokeh_theme())
# Panel's Fast design without that web font, with that theme: a subclass of the same name,
# as Panel derives the paths of a design's own files from its class name
OFFLINE_FAST = type("Fast", (pn.theme.Fast,), {
    "_resources": {k: v for k, v in pn.theme.Fast._resources.items() if k != "font"},
    "_themes": {**pn.theme.Fast._themes, "default": FastLight},
    "__doc__": "Panel's Fast design without its web font (Open Sans from Google's servers), "
               "its light theme's Bokeh theme one object (:class:`FastLight`)."})


def busy_spinner() -> pn.indicators.LoadingSpinner:
    """The header's spinner, on while a release of this session waits for its first stage
    (or a download is built; refinements do not turn it: each title states the grid it
    shows). Panel's own busy indicator
    follows the whole process: every page's spinner turned whenever anyone worked). It
    shows at once but turns only after 0.5 s, the redraw target: a turning spinner cost
    headless chromium about 0.25 s of CPU per press (docs/dashboard.md)."""
    return pn.indicators.LoadingSpinner(
        value=False, width=20, height=20, color="light", bgcolor="dark",
        stylesheets=[":host(.loader.spin) div::after { animation-delay: 0.5s; }"])


def _report_download(state: DashboardState, session: Session):
    """The report button's callback: the report (minutes of work) is built in a process of
    its own (:func:`app.report.report_bytes`), waited for on a worker thread as a
    refinement (one thread at most, after every slider's first stage), never on the event
    loop that serves every session; the session's spinner turns meanwhile (``spin``: a
    refinement does not turn it otherwise)."""
    waiting: list = []  # the clicks still waiting (a newer click's build serves them all)

    def apply(result) -> None:
        if result is None:  # (the first stage is a no-op)
            return
        for future in waiting:
            if not future.done():
                future.set_result(result)
        waiting.clear()

    async def build() -> io.BytesIO:
        done = asyncio.get_running_loop().create_future()
        waiting.append(done)
        inputs = state.inputs()
        session.run("report", (lambda: None, lambda: report_bytes(inputs)), apply, spin=True)
        result = await done
        if isinstance(result, Exception):  # as text, inside the file the user asked for
            message = html.escape(f"The report could not be built: {result}")
            return io.BytesIO(f"<!DOCTYPE html><p>{message}</p>".encode())
        return result

    return build


def local_dist() -> str:
    """The address of the server's own copy of Panel's files, for the current session's
    page (behind the session's relative path, if any)."""
    rel = pn.state.rel_path
    return f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST


def create_app() -> None:
    """Build one session's page (one DashboardState and one work Session per session) into
    Panel's current document; the document's model graph is computed once at the end
    instead of after every root added (about 60 ms of a page's 0.4 s)."""
    doc = pn.state.curdoc
    # the page's stylesheets from this server from the first model on: Panel sets the
    # document's dist_url only when it renders the page, and a model built for a document
    # without it (or one attached after the render) keeps Panel's CDN address
    doc._template_variables["dist_url"] = local_dist()
    page = build_page()
    with doc.models.freeze():
        page.server_doc(doc, title=page.title)


def build_page() -> pn.template.FastListTemplate:
    """One session's page (one DashboardState and one work Session per session)."""
    state = DashboardState()
    errors = _location(state) if pn.state.curdoc is not None else []
    doc = pn.state.curdoc if pn.state.curdoc and pn.state.curdoc.session_context else None
    spinner = busy_spinner()
    session = Session(doc, on_busy=lambda busy: setattr(spinner, "value", busy))
    if doc is not None:
        doc.on_session_destroyed(lambda _ctx: (session.close(), COLLECTOR.closed()))
    message = "\n".join(["Ignored URL values:", *errors]) if errors else ""
    alert = pn.pane.Bokeh(text_div(message,
                                   color="#842029", background="#f8d7da", padding="8px",
                                   border_radius="4px"),
                          visible=bool(errors), sizing_mode="stretch_width")
    views = [cls(state=state, session=session, visible=i == 0) for i, cls in enumerate(VIEWS)]
    history, bif = (next(v for v in views if isinstance(v, cls))
                    for cls in (HistoryView, BifurcationView))
    downloads = pn.Row(
        pn.widgets.FileDownload(callback=history.csv, filename="time_histories.csv",
                                label="Time histories (CSV)", color="primary"),
        pn.widgets.FileDownload(callback=bif.csv, filename="perigee_samples.csv",
                                label="Perigee samples (CSV)", color="primary"),
        pn.widgets.FileDownload(callback=_report_download(state, session),
                                filename="tether_review_report.html",
                                label="Review report (HTML)", color="success"))
    tabs = pn.Tabs(*((v.title, v) for v in views), dynamic=True, sizing_mode="stretch_width")
    if Studies.directory is not None:  # tether-dashboard --studies DIR
        tabs.append((StudyView.title, StudyView(session=session)))

    def show(event) -> None:
        for i, view in enumerate(views):
            view.visible = i == event.new

    tabs.param.watch(show, "active")
    main, rest = controls(state)
    page = pn.template.FastListTemplate(
        title="Dual-probe tether dynamics: the Note and consistent physics",
        sidebar=[alert, main, MissionCard(state=state, session=session), rest, about()],
        main=[downloads, tabs], sidebar_width=360,
        header=[spinner], busy_indicator=None, font=SYSTEM_FONTS, design=OFFLINE_FAST)
    return page
