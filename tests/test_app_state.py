"""Dashboard state and views without a browser (issue 5)."""

import csv
import dataclasses
import io
import urllib.parse

import holoviews as hv
import numpy as np
import panel as pn
import param
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tethermodel as tm
from app.live import LivePlot, draw
from app.plots import MESHES, Layer, Plot, wrap_title
from app.state import QUERY, DashboardState
from app.views import (
    VIEWS,
    BifurcationView,
    DragView,
    HistoryView,
    _guard,
    at_level,
)

NON_DEFAULT = {"eps_m": 0.3, "eps_L": 0.05, "e": 0.01, "H": 12.5, "models": ["exact", "note"],
               "drag": False, "atmosphere": "ussa1976", "probe_altitude": 140.0, "orbits": 7,
               "overlays": ["eq12", "eq5"], "alpha1_0": 2.5, "alpha2_0": -1.0,
               "strobe_orbits": 40, "tether_density": 1440.0, "youngs_modulus": 60.0,
               "damping_ratio": 0.1, "beads": 6, "inclination": 51.5, "rotating_air": True,
               "beta0": 1.5, "target_altitude": 120.0, "min_separation": 2.5,
               "max_pitch": 12.5, "min_tension_fraction": 0.3, "e_max": 0.02,
               "design_axes": "eps_L,probe_altitude"}


def _curve(y, label: str = "", *more: Layer) -> Plot:
    """A plot of one curve through (0, y[0]), (1, y[1]) (and more layers)."""
    return Plot((Layer(hv.Curve, (np.array([0.0, 1.0]), np.asarray(y, float)), ("x", "y"),
                       label), *more), {})


def test_every_control_has_a_query_name_and_a_non_default_test_value():
    names = {n for n in DashboardState.param if n != "name"}
    assert names == set(QUERY) == set(NON_DEFAULT)
    s = DashboardState()
    assert all(getattr(s, n) != v for n, v in NON_DEFAULT.items())


def test_controls_change_model_parameters():
    s = DashboardState()
    s.eps_m, s.eps_L, s.e, s.probe_altitude, s.H = 0.3, 0.05, 0.01, 140.0, 12.0
    p = s.params()
    assert (p.eps_m, p.eps_L, p.e) == (0.3, 0.05, 0.01)
    m = s.mission()
    assert m.perigee_altitude == pytest.approx(240e3) and m.probe_perigee_altitude == 140e3
    assert m.atmosphere.H == 12e3
    s.atmosphere = "ussa1976"
    assert type(s.mission().atmosphere).__name__ == "USSA1976"


def _plots(view) -> list[LivePlot]:
    return [item for item in view._items if isinstance(item, LivePlot)]


def test_every_control_round_trips_through_the_url():
    """The query the app writes (as Tornado parses it: name -> list of bytes) reads back
    to the same state, and a default state's query reads back to the defaults."""
    a = DashboardState()
    a.param.update(**NON_DEFAULT)
    query = a.query()
    for name in QUERY.values():
        assert f"{name}=" in query
    args = {k: [x.encode() for x in v]
            for k, v in urllib.parse.parse_qs(query[1:], keep_blank_values=True).items()}
    b = DashboardState()
    assert b.apply_query(args) == []
    assert {n: getattr(b, n) for n in NON_DEFAULT} == NON_DEFAULT
    c = DashboardState()
    assert c.apply_query(urllib.parse.parse_qs(DashboardState().query()[1:])) == []
    assert c.query() == DashboardState().query()


def test_hand_written_query_values():
    s = DashboardState()
    assert s.apply_query({"models": "note,exact", "drag": "false", "overlays": '["eq13"]',
                          "orbits": "20", "e": "0.02"}) == []
    assert s.models == ["note", "exact"] and s.drag is False and s.overlays == ["eq13"]
    assert s.orbits == 20 and s.e == 0.02


@pytest.mark.parametrize("query, name", [
    ({"eps_L": "-1"}, "eps_L"), ({"eps_m": "abc"}, "eps_m"), ({"e": "0.5"}, "e"),
    ({"H": "nan"}, "H"), ({"models": "warp"}, "models"), ({"atmosphere": "mars"}, "atmosphere"),
    ({"orbits": "2.5"}, "orbits"), ({"drag": "maybe"}, "drag"),
])
def test_bad_query_values_give_a_message_and_keep_the_default(query, name):
    s = DashboardState()
    default = getattr(s, name)
    errors = s.apply_query({**query, "eps_m": query.get("eps_m", "0.4")})
    assert len(errors) == 1 and errors[0].startswith(f"{name} must be")
    assert getattr(s, name) == default
    assert name == "eps_m" or s.eps_m == 0.4  # the good values still apply


@pytest.mark.slow
def test_views_render_and_downloads_parse():
    s = DashboardState(orbits=2, strobe_orbits=10, overlays=["eq5", "corrected"])
    from bokeh.models import Div, GlyphRenderer
    from bokeh.models import Plot as Figure

    from app import compute

    for cls in VIEWS:
        view = cls(state=s)
        # its coarse stages only (those of the first paint): the test is the drawing
        view.levels = tuple(lv for lv in cls.levels if lv == compute.COARSE) or (compute.COARSE,)
        out = view._build()  # as its pane builds it: drawn at once without a server
        assert isinstance(out, pn.Column)
        plots = _plots(view)
        assert plots
        for plot in plots:  # every plot drew a figure with data, none an error text
            fig = plot.pane.object
            assert isinstance(fig, Figure), (cls.__name__, getattr(fig, "text", fig))
            sizes = [len(next(iter(r.data_source.data.values()), ()))
                     for r in fig.renderers if isinstance(r, GlyphRenderer)]
            assert sizes and max(sizes) > 0
        for pane in out.select(pn.pane.Bokeh):
            assert not isinstance(pane.object, Div) or not pane.visible
    rows = list(csv.DictReader(io.StringIO(HistoryView(state=s).csv().read())))
    assert {r["curve"] for r in rows} == {"note", "tidal", "eq5"}
    rows = list(csv.DictReader(BifurcationView(state=s).csv()))
    # both chosen models (tidal, note), without and with drag, 200 e (the finest stage),
    # the start and 10 perigee passes
    assert len(rows) == 2 * 2 * 200 * 11 and set(rows[0]) >= {"e", "alpha1", "alpha2", "drag"}
    assert {r["model"] for r in rows} == {"tidal", "note"}


def test_a_failing_view_shows_a_message_instead_of_raising():
    out = _guard(lambda: 1 / 0)()
    assert out.object.render_as_text and "Could not compute" in out.object.text


def test_one_set_of_inputs_behind_the_dashboard_the_cli_and_the_report():
    """The state has one parameter per field of Inputs, with its default; the CLI's
    defaults are the same inputs (so `tethermodel report` and the report button render the
    same review); a control's value reaches the inputs."""
    import dataclasses

    from app.cli import _inputs, parser
    from app.inputs import DEFAULT, Inputs
    from tethermodel.review import DEFAULTS as REVIEW

    s = DashboardState()
    names = {n for n in s.param if n != "name"}
    assert names == {f.name for f in dataclasses.fields(Inputs)}
    assert s.inputs() == DEFAULT
    for cmd in ("report", "figure fig1"):
        assert _inputs(parser().parse_args([*cmd.split(), "--out", "x"])) == DEFAULT, cmd
    for cmd in ("claims", "steady"):  # the headless commands' defaults are the same
        args = parser().parse_args([cmd])
        assert {n: getattr(args, n) for n in REVIEW if n != "models"} == {
            n: getattr(DEFAULT, n) for n in REVIEW if n != "models"}, cmd
        assert args.model == DEFAULT.model
    s.param.update(eps_m=0.7, models=["exact"], overlays=[])
    assert s.inputs() == DEFAULT.replace(eps_m=0.7, models=("exact",), overlays=())


def test_a_view_redraws_only_while_shown_and_rebuilds_without_leaking_plots():
    """Plots follow their data parameters while the view is shown; a hidden view redraws
    nothing until shown; a rebuild (new models) replaces the plots' streams."""
    from bokeh.document import Document

    s = DashboardState()
    view = DragView(state=s, visible=False)
    calls = []
    view.plot = lambda: calls.append(s.H) or _curve([s.H, s.H])
    doc = Document()
    pn.panel(view).get_root(doc)
    built = len(calls)
    assert built >= 1
    s.H = 11.0  # hidden: nothing is redrawn
    assert len(calls) == built
    view.visible = True  # shown: it catches up once
    assert calls[-1] == 11.0 and len(calls) == built + 1
    s.H = 12.0
    assert calls[-1] == 12.0 and len(calls) == built + 2
    hist = HistoryView(state=s)
    pn.panel(hist).get_root(doc)
    n = len(_plots(hist))
    for models in (["note"], ["tidal", "exact"], ["note", "tidal"]):
        s.models = models
    assert len(_plots(hist)) == n


def _all_views(s: DashboardState):
    """(document, views): every view of state s but the heavy ones (a lumped run, a design
    search: app.views.View.heavy) rendered into one Bokeh document. Each redraws in its
    first two stages only (the first, and the one that completes it: Fig. 1's second
    model, the map's other drag setting), the last of them its views' level: what a redraw
    pushes is the same at every resolution, and the finest stages cost most of a minute."""
    from bokeh.document import Document

    doc = Document()
    views = [cls(state=s) for cls in VIEWS if not cls.heavy]
    for view in views:
        view.levels = view.levels[:2]
        doc.add_root(pn.panel(view).get_root(doc))
    return doc, views


@pytest.mark.slow
def test_plots_draw_on_canvas_and_a_redraw_changes_data_not_layout():
    """Plots use Bokeh's canvas backend (WebGL without a GPU made every repaint copy the
    WebGL canvas, docs/dashboard.md), and a slider redraw only sends data: no figure's
    size or sizing mode changes (which made the browser lay the page out twice)."""
    from bokeh.models import Plot

    s = DashboardState()
    doc, views = _all_views(s)
    figures = [m for m in doc.models if isinstance(m, Plot)]
    assert len(figures) == sum(len(_plots(view)) for view in views) > 0  # (every plot drawn)
    assert {f.output_backend for f in figures} == {"canvas"}
    changed = []
    doc.on_change(lambda event: changed.append(getattr(event, "attr", None)))
    s.param.update(eps_m=0.6, eps_L=0.08)
    assert "data" in changed
    assert not {"sizing_mode", "width", "height"} & set(changed), changed


def _shows(layer: Layer) -> bool:
    """Whether a layer counts in a free axis's fit: a mesh only while a cell shows a value
    (Fig. 1's image at its coarse stages shows none)."""
    return layer.kind not in MESHES or bool(np.isfinite(np.asarray(layer.data[2], float)).any())


@pytest.mark.slow
def test_a_pushed_redraw_draws_what_a_fresh_drawing_draws():
    """A slider redraw pushes new data into the drawn figures (no new Bokeh models), and
    each then holds what a fresh drawing of the new plot (app.live.draw, the one renderer:
    the exported figures and the report draw so too) holds: every glyph's columns in the
    same order, the colour scales, the spans, the title and both axes' ranges; a free
    axis holds all the data with at most HoloViews' padding (0.1 of the span per side)."""
    from bokeh.models import ContinuousColorMapper, GlyphRenderer, Span

    s = DashboardState()
    doc, views = _all_views(s)
    plots = [plot for view in views for plot in _plots(view)]
    assert all(_plots(view) for view in views)  # every view draws
    figures = [p.pane.object for p in plots]
    models = {m.id for m in doc.models}
    s.param.update(eps_m=0.62, eps_L=0.09, e=0.013, H=11.0)
    assert {m.id for m in doc.models} == models  # nothing re-rendered, nothing new
    mappers = meshes = 0
    drawn_at = [view.levels[-1] for view in views for _ in _plots(view)]
    for plot, figure, lv in zip(plots, figures, drawn_at, strict=True):
        assert plot.pane.object is figure
        with at_level(lv):
            new = plot.current()
        meshes += sum(layer.kind in MESHES for layer in new.layers)
        fresh = draw(new).figure
        assert figure.title.text == fresh.title.text == new.opts.get("title", "")
        glyphs = [r for r in figure.renderers if isinstance(r, GlyphRenderer)]
        refs = [r for r in fresh.renderers if isinstance(r, GlyphRenderer)]
        assert len(glyphs) == len(refs)
        for drawn, ref in zip(glyphs, refs, strict=True):
            old, want = drawn.data_source.data, ref.data_source.data
            assert list(old) == list(want)
            for k in want:
                np.testing.assert_array_equal(np.asarray(old[k], float),
                                              np.asarray(want[k], float))
        for drawn, ref in zip(figure.select(ContinuousColorMapper),
                              fresh.select(ContinuousColorMapper), strict=True):
            assert type(drawn) is type(ref)
            assert (drawn.low, drawn.high) == (ref.low, ref.high)  # the map's colour scale
            mappers += 1
        spans = [m.location for m in figure.renderers if isinstance(m, Span)]
        assert spans == [m.location for m in fresh.renderers if isinstance(m, Span)]
        assert len(spans) == sum(layer.kind in (hv.VLine, hv.HLine) for layer in new.layers)
        for axis, name in enumerate(("x_range", "y_range")):
            rng, ref = getattr(figure, name), getattr(fresh, name)
            assert (rng.start, rng.end) == (ref.start, ref.end)
            limits = new.opts.get(("xlim", "ylim")[axis])
            if limits is not None:
                assert (rng.start, rng.end) == tuple(limits)
                continue
            line = (hv.VLine, hv.HLine)[axis]
            values = np.concatenate([np.atleast_1d(np.asarray(
                layer.data if layer.kind is line else layer.data[axis], dtype=float).ravel())
                for layer in new.layers if (layer.kind not in (hv.VLine, hv.HLine)
                                            or layer.kind is line) and _shows(layer)])
            values = values[np.isfinite(values)]
            log = new.opts.get(("logx", "logy")[axis], False)
            f = np.log10 if log else (lambda v: v)
            lo, hi = f(values[values > 0] if log else values).min(), f(values).max()
            span = hi - lo
            # (a mesh's cells reach half a cell beyond its centres)
            cell = max((np.ptp(layer.data[axis]) / max(len(layer.data[axis]) - 1, 1) / 2
                        for layer in new.layers if layer.kind in MESHES and _shows(layer)),
                       default=0.0)
            assert f(rng.start) <= lo and f(rng.end) >= hi
            assert f(rng.start) >= lo - 0.1 * span - cell - 1e-12
            assert f(rng.end) <= hi + 0.1 * span + cell + 1e-12
    assert mappers == meshes > 0  # (each mesh's colour scale compared)


def test_an_exported_figure_is_the_plots_its_view_draws_row_by_row():
    """A view lists its plots once (build); the exported figure is those plots, laid out
    row by row: Fig. 1 draws a column per model (alpha1, alpha2, the phase portrait), so
    its file's first row is each model's alpha1, its last the portraits; the eigenmodes
    draw the two mode chains side by side above the frequencies."""
    from app import compute
    from app.inputs import DEFAULT
    from app.report import figure

    fig1 = figure("fig1", DEFAULT.replace(models=("tidal", "note")), compute.COARSE)
    assert fig1.columns == 2
    rows = [[plot.layers[0].dims[1][0] for plot in fig1.plots[r:r + 2]] for r in (0, 2, 4)]
    assert rows == [["alpha1", "alpha1"], ["alpha2", "alpha2"], ["dalpha2", "dalpha2"]]
    assert [fig1.plots[k].opts["title"].split(" model")[0] for k in (0, 1)] == [
        "Fig. 1, tidal", "Fig. 1, note"]
    modes = figure("modes", DEFAULT, compute.COARSE)
    assert modes.columns == 2 and [p.opts["title"][:6] for p in modes.plots] == [
        "mode 1", "mode 2", "eigenf"]


def test_a_plot_with_other_layers_is_rendered_afresh():
    """When the layers change (here a curve's label), the redraw renders a new figure
    instead of pushing data into the old one."""
    from bokeh.models import GlyphRenderer

    label = ["a"]
    plot = LivePlot(lambda: _curve([1, 2], label[0], Layer(hv.VLine, 0.5)))
    assert plot.pane.object is None  # drawn by its first redraw (off the loop in a server)
    plot.redraw()
    first = plot.pane.object
    plot.redraw()
    assert plot.pane.object is first
    label[0] = "b"
    plot.redraw()
    assert plot.pane.object is not first
    assert [r.data_source.data["y"].tolist() for r in plot.pane.object.renderers
            if isinstance(r, GlyphRenderer)] == [[1, 2]]


def test_a_first_paint_is_a_costly_apply_and_a_push_is_not():
    """Issue 30 item 2: what a view tells its Session of a result (``costly``: whether its
    apply attaches new models, and so waits for the cheaper applies queued on the loop):
    its first paint does, a redraw of the same layers does not, an error does."""
    s = DashboardState()
    view, fresh = HistoryView(state=s), HistoryView(state=s)
    view._build()  # (without a server the first paint is applied at once)
    fresh.build()  # its plots, not drawn yet
    assert fresh._attaches(fresh._compute())
    assert not view._attaches(view._compute())
    assert view._attaches(RuntimeError("x"))


def test_a_first_paint_s_figures_are_drawn_in_the_worker_thread(monkeypatch):
    """Issue 30 item 2: a stage draws the figures its first paint attaches in the thread
    that computes it (``LivePlot.drawn``: 25-35 ms each), and the apply attaches those very
    figures: it draws none itself; a redraw of the same layers draws none at all."""
    import threading

    from app import live

    drawn, made = [], live.draw

    def draw(plot):
        figure = made(plot)
        drawn.append((threading.current_thread(), figure.figure))
        return figure

    monkeypatch.setattr(live, "draw", draw)
    view = HistoryView(state=DashboardState())
    view.build()  # its plots, not drawn yet
    results = []
    worker = threading.Thread(target=lambda: results.append(view._compute()))
    worker.start()
    worker.join()
    view._apply(results[0])
    plots = [item for item in view._items if isinstance(item, LivePlot)]
    assert len(drawn) == len(plots) > 0
    assert all(thread is worker for thread, _ in drawn)
    assert [item.pane.object for item in plots] == [figure for _, figure in drawn]
    view.state.eps_m = 0.61  # (computed and applied here: no server)
    assert len(drawn) == len(plots)


def test_a_figure_is_themed_where_it_is_drawn_and_not_again_as_it_attaches(monkeypatch):
    """Issue 30 item 2: the design's Bokeh theme is one object with Panel's Fast values
    (Panel's builds a new one at every read, so each model of a figure a first paint
    attached was themed twice more on the event loop); a stage themes the figures it draws
    with its document's theme, and the pane's theming and the document's as the figure
    attaches then change no model. Without the stage's theming they would (the control)."""
    from bokeh.core.has_props import HasProps
    from bokeh.document import Document
    from panel.theme.fast import FastDefaultTheme

    from app.main import BOKEH_THEME, OFFLINE_FAST
    from app.work import Session

    design = OFFLINE_FAST()
    assert design.theme.bokeh_theme is OFFLINE_FAST().theme.bokeh_theme is BOKEH_THEME
    assert BOKEH_THEME._json == FastDefaultTheme().bokeh_theme._json
    rethemed, apply_theme = [], HasProps.apply_theme

    def counted(model, values):
        if values and model.themed_values() is not values:  # (Bokeh's own no-op test)
            rethemed.append(model)
        apply_theme(model, values)

    monkeypatch.setattr(HasProps, "apply_theme", counted)
    doc = Document()
    doc.theme = BOKEH_THEME
    view = HistoryView(state=DashboardState(), session=Session(doc))
    view.build()
    assert view.session.theme is BOKEH_THEME
    items, values, drawings = view._compute()
    figures = [d.figure for d in drawings if d is not None]
    assert len(figures) == sum(isinstance(item, LivePlot) for item in items) > 0
    rethemed.clear()
    for fig in figures:  # as the pane attaches it (panel.pane.Bokeh), then the document
        design.apply_bokeh_theme_to_model(fig)
        doc.add_root(fig)
    assert rethemed == []
    bare = items[0].drawn(values[0]).figure  # drawn without the theme
    design.apply_bokeh_theme_to_model(bare)
    assert rethemed
    rethemed.clear()  # Panel's own theme, a new one at every read, themes it again
    pn.theme.Fast().apply_bokeh_theme_to_model(bare)
    assert rethemed


def test_a_plot_whose_data_fails_shows_the_error_and_recovers():
    """A redraw that raises shows the message in place of the plot (the session goes on);
    the next good redraw draws the plot again."""
    from bokeh.models import Div, Plot

    fail = [False]

    def element():
        if fail[0]:
            raise ValueError("eps_L out of range")
        return _curve([1, 2])

    plot = LivePlot(element)
    plot.redraw()
    fail[0] = True
    plot.redraw()
    assert isinstance(plot.pane.object, Div) and "eps_L out of range" in plot.pane.object.text
    fail[0] = False
    plot.redraw()
    assert isinstance(plot.pane.object, Plot)


def render(plot):
    """The figure of ``plot``, as the dashboard and every file draw it."""
    return draw(plot).figure


def test_the_map_legend_covers_no_cell():
    """The parameter map's legend sits below the plot, not over the cells, and its line
    samples show (the resonance lines are white: the legend is dark)."""
    from bokeh.models import Legend

    from app import plots

    xs, ys = np.linspace(0.2, 1.0, 4), np.linspace(0.01, 0.3, 3)
    fig = render(plots.parameter_map(xs, ys, np.ones((3, 4)), "note", "t", (0.5, 0.05)))
    legends = list(fig.select(type=Legend))
    assert legends and all(lg in fig.below for lg in legends)
    assert not any(lg in fig.center for lg in legends)
    assert all(lg.background_fill_color == "#404040" and lg.background_fill_alpha == 1.0
               for lg in legends)


def test_fig1_legend_lists_only_what_is_drawn():
    """Fig. 1's legend (issue 19): the chaotic / tumbled entries only when some samples are,
    and no drag drawn over with drag (rings over dots: neither hides the other)."""
    from bokeh.models import Legend

    from app import plots

    es = np.linspace(0, 0.01, 3)
    st = np.zeros((3, 4, 4))
    calm = {False: (es, st, np.zeros(3, bool)), True: (es, st + 0.01, np.zeros(3, bool))}
    def listed(fig):
        return [item.label["value"] for lg in fig.select(type=Legend) for item in lg.items
                if item.visible]

    assert listed(render(plots.bifurcation(calm, 0, 0.005))) == ["with drag", "no drag"]
    wild = {**calm, True: (es, st + 0.01, np.array([False, True, False]))}
    assert listed(render(plots.bifurcation(wild, 0, 0.005))) == [
        "with drag", "with drag: chaotic / tumbled", "no drag"]
    # a live redraw lists the entry as it appears, in place
    drawn = LivePlot(lambda: plots.bifurcation(calm, 0, 0.005))
    drawn.redraw()
    figure = drawn.pane.object
    drawn.show(plots.bifurcation(wild, 0, 0.005))
    assert drawn.pane.object is figure
    assert "with drag: chaotic / tumbled" in listed(figure)


def _dense_fig1(seed: int = 0, n_e: int = 60, perigees: int = 200) -> dict:
    """Fig. 1's data {drag: (e, states, irregular)} with more samples than RASTER_SAMPLES:
    random angles, a few irregular eccentricities, a few samples past 90 deg or NaN."""
    rng = np.random.default_rng(seed)
    es = np.linspace(0, 0.02, n_e)
    out = {}
    for drag in (False, True):
        st = rng.normal(0, 0.05 + 0.05 * drag, (n_e, perigees + 1, 4))
        st[3, 5:, 0] = np.nan
        st[7, 9, 0] = 2.0  # (115 deg: not drawn)
        bad = np.zeros(n_e, bool)
        bad[[2, 40]] = True
        out[drag] = (es, st, bad)
    return out


def test_a_dense_fig1_panel_is_an_image_of_its_samples():
    """Past RASTER_SAMPLES samples a Fig. 1 panel is an image: each cell's class, found
    here by an independent binning (numpy's histogram2d over the same rows and a column
    per e), is the last drawn of those that fall in it, in the scatters' order (with drag,
    its chaotic / tumbled samples, no drag, its chaotic / tumbled samples), or NaN. The
    scatters are then empty, and the legend lists what the scatters would (the classes
    with samples: the legend does not change with the stage)."""
    from bokeh.models import Legend

    from app import plots
    from app.compute import DEG

    data = _dense_fig1()
    assert data[False][1].shape[0] * data[False][1].shape[1] > plots.RASTER_SAMPLES
    ylim = (-8.0, 8.0)
    plot = plots.bifurcation(data, 0, 0.01, ylim=ylim)
    image = plot.layers[0]
    xs, ys, codes = image.data
    assert image.kind is hv.Image and codes.shape == (plots.RASTER_ROWS, 60)
    assert np.array_equal(xs, data[False][0])
    rows = np.linspace(*ylim, plots.RASTER_ROWS + 1)
    cols = np.r_[xs[0] - 1e-9, 0.5 * (xs[1:] + xs[:-1]), xs[-1] + 1e-9]

    def cells(drag, irregular):
        es, st, bad = data[drag]
        keep = bad == irregular
        y = st[keep, :, 0].ravel() * DEG
        e = np.repeat(es[keep], st.shape[1])
        ok = np.isfinite(y) & (np.abs(y) < 90)
        return np.histogram2d(y[ok], e[ok], bins=(rows, cols))[0] > 0

    expect = np.full(codes.shape, np.nan)
    order = [cells(True, False), cells(True, True), cells(False, False), cells(False, True)]
    for code, hit in enumerate(order):
        assert hit.any()
        expect[hit] = code
    assert (order[0] & order[2]).any()  # (cells where no drag hides with drag)
    assert np.array_equal(codes, expect, equal_nan=True)
    assert [label for label, _ in plots.RASTER_CLASSES] == [
        "with drag", "with drag: chaotic / tumbled", "no drag", "no drag: chaotic / tumbled"]
    scatters = [layer for layer in plot.layers if layer.kind is hv.Scatter]
    assert not any(layer.drawn for layer in scatters)
    listed = [item.label["value"] for lg in render(plot).select(type=Legend)
              for item in lg.items if item.visible]
    sparse = plots.bifurcation({d: (v[0][:40], v[1][:40, :5], v[2][:40])
                                for d, v in data.items()}, 0, 0.01, ylim=ylim)
    assert not any(layer.kind is hv.Image and np.isfinite(layer.data[2]).any()
                   for layer in sparse.layers)
    assert listed == [item.label["value"] for lg in render(sparse).select(type=Legend)
                      for item in lg.items if item.visible]
    assert listed == [label for label, _ in plots.RASTER_CLASSES]


def test_a_fig1_panel_pushes_between_scatter_and_image_in_place():
    """A stage with few samples draws scatters, the finest one an image, into the same
    figure: the push moves the image's frame to the new eccentricities and empties the
    scatters; the next coarse stage empties the image again."""
    from app import plots

    dense = _dense_fig1()
    es = np.linspace(0, 0.04, 5)
    sparse = {d: (es, v[1][:5, :4], v[2][:5]) for d, v in dense.items()}
    drawn = LivePlot(lambda: plots.bifurcation(sparse, 0, 0.01, ylim=(-8.0, 8.0)))
    drawn.redraw()
    figure = drawn.pane.object
    image = figure.renderers[0].data_source

    def points():
        return sum(np.isfinite(np.asarray(r.data_source.data["alpha1"], float)).sum()
                   for r in figure.renderers[1:] if "alpha1" in getattr(
                       getattr(r, "data_source", None), "data", {}))

    assert np.isnan(image.data["image"][0]).all() and points() > 0
    drawn.show(plots.bifurcation(dense, 0, 0.01, ylim=(-8.0, 8.0)))
    assert drawn.pane.object is figure
    assert image.data["image"][0].shape == (plots.RASTER_ROWS, 60)
    step = 0.02 / 59
    assert image.data["x"][0] == pytest.approx(-step / 2) and points() == 0
    assert image.data["dw"][0] == pytest.approx(60 * step)
    drawn.show(plots.bifurcation(sparse, 0, 0.01, ylim=(-8.0, 8.0)))
    assert drawn.pane.object is figure
    assert np.isnan(image.data["image"][0]).all() and points() > 0


def test_a_result_is_cached_on_the_inputs_it_reads():
    """Another control's change keeps a cached result: Fig. 1 reads neither the histories'
    orbits nor the models after the first, its part without drag (and the phase portrait's,
    the map's, a history's) not the atmosphere, the drag summary not the eccentricity."""
    from app import compute
    from app.inputs import DEFAULT

    a = DEFAULT.replace(strobe_orbits=10)
    first = compute.bifurcation(a, level=compute.COARSE)
    again = compute.bifurcation(a.replace(orbits=3, models=("tidal", "exact")),
                                level=compute.COARSE)
    assert all(again[drag] is first[drag] for drag in (False, True))
    other = compute.bifurcation(a.replace(models=("note",)), level=compute.COARSE)
    assert not any(other[drag] is first[drag] for drag in (False, True))
    for h, atmosphere in ((DEFAULT.H * 1.5, DEFAULT.atmosphere), (DEFAULT.H, "ussa1976")):
        b = a.replace(H=h, atmosphere=atmosphere)
        airless = compute.bifurcation(b, level=compute.COARSE)
        assert airless[False] is first[False] and airless[True] is not first[True]
        for result in (lambda x, drag: compute.phase(x, x.model, level=compute.COARSE)[drag],
                       lambda x, drag: compute.parameter_map(x, drag, level=compute.COARSE)):
            assert result(b, False) is result(a, False)
            assert result(b, True) is not result(a, True)
        kept = {drag: compute.history(b.replace(orbits=2, drag=drag), "note")
                is compute.history(a.replace(orbits=2, drag=drag), "note")
                for drag in (False, True)}
        assert kept == {False: True, True: False}
    assert compute.drag_summary(DEFAULT.replace(e=0.05)) is compute.drag_summary(DEFAULT)


def test_an_atmosphere_that_does_not_read_H_keeps_its_results_on_an_H_release():
    """H is the exponential air's alone: with the standard atmosphere an H change makes
    the same mission, and keeps every cached result with drag (Fig. 1's, the map's, a
    history's, the drag summary); with the exponential air it changes them."""
    from app import compute
    from app.inputs import DEFAULT

    for atmosphere, kept in (("ussa1976", True), ("exponential", False)):
        a = DEFAULT.replace(strobe_orbits=10, atmosphere=atmosphere)
        b = a.replace(H=DEFAULT.H * 1.5)
        assert (a.mission() == b.mission()) is kept
        results = (lambda x: compute.bifurcation(x, level=compute.COARSE)[True],
                   lambda x: compute.parameter_map(x, True, level=compute.COARSE),
                   lambda x: compute.history(x.replace(orbits=2), "note"),
                   compute.drag_summary)
        assert [(r(b) is r(a)) for r in results] == [kept] * len(results)


@pytest.mark.parametrize("atmosphere", ["exponential", "ussa1976"])
def test_a_title_names_the_air_its_data_were_computed_in(atmosphere):
    """Issue 30 item 4: the titles of the time histories, Fig. 1, the map and the density
    profile state the scale height where the air reads one (the exponential), and the
    atmosphere's name where it does not (a standard atmosphere has its own: "H = 9 km"
    over a USSA1976 result named an air it was not computed in)."""
    from app import compute
    from app.views import MapView

    s = DashboardState(atmosphere=atmosphere, H=9.0, strobe_orbits=10, orbits=2)
    titles = []
    for kind in (HistoryView, BifurcationView, MapView, DragView):
        view = kind(state=s)
        view._build()
        with at_level(compute.COARSE):
            titles += [item.compute().opts["title"].replace("\n", " ")
                       for item in view._items if isinstance(item, LivePlot)]
    stating = [t for t in titles if t.startswith(("α", "Fig. 1", "Fig. 2", "probe 1"))]
    assert len(stating) == 3 + 2 + 4 + 1  # histories, Fig. 1's models, the maps, the air
    said = {("H = 9 km" in t, "ussa1976 air" in t, "exponential air" in t) for t in stating}
    exponential = atmosphere == "exponential"
    assert said <= {(exponential, not exponential, False), (exponential, False, True)}
    assert ("exponential air" in stating[-1]) is exponential  # the profile names it


def test_a_marker_move_redraws_the_map_as_finely_as_it_is_drawn(monkeypatch):
    """A release the maps do not read (eps_m, eps_L: the current-point marker only) draws,
    from its first stage on, the finest maps already computed, their titles saying that
    grid, and computes nothing: before, each such release flashed the coarse stage's blocks
    over a finished map and its title claimed the coarse grid. A release the maps read (e)
    still starts at the coarse stage. (The levels' grids made small: 2, 3 and 4 points.)"""
    from app import compute
    from app.views import MapView, _thread_values

    monkeypatch.setattr(compute, "MAP_LEVELS", (2, 3, 4))
    s = DashboardState()
    view = MapView(state=s)
    view._build()
    inputs = s.inputs()
    for i, lv in enumerate(view.levels):  # drawn in full
        view._stage(lv, inputs, i)()
    parts = []
    part = compute._map_part
    monkeypatch.setattr(compute, "_map_part", lambda *a: parts.append(a) or part(*a))

    def first_stage(inputs) -> list:  # [(title, plot)] of the first stage's maps
        with _thread_values(level=view.levels[0], stage=0, inputs=inputs):
            drawn = [item.compute() for item in view._items if isinstance(item, LivePlot)]
        return [(" ".join(p.opts["title"].split()), p) for p in drawn if isinstance(p, Plot)]

    moved = first_stage(inputs.replace(eps_m=0.8, eps_L=0.2))
    assert len(moved) == 2 and not parts  # the chosen drag setting's two maps, no work
    fine = compute.parameter_map(inputs, inputs.drag)
    for (title, plot), values in zip(moved, fine[2:4], strict=True):
        assert "4 x 4 grid" in title
        mesh = next(layer for layer in plot.layers if layer.kind in MESHES)
        assert np.array_equal(np.asarray(mesh.data[2], float), values, equal_nan=True)
    assert all("2 x 2 grid" in t for t, _ in first_stage(inputs.replace(e=0.004))) and parts
    with at_level(compute.COARSE):  # an exported figure: the level it asks, cached or not
        exported = [p.opts["title"] for p in view.figures()]
    assert len(exported) == 4 and all("2 x 2 grid" in " ".join(t.split()) for t in exported)


def test_a_result_without_drag_is_the_same_in_any_atmosphere():
    """What lets an atmosphere's change keep the results without drag: Fig. 1's part without
    drag computed in another atmosphere is bit for bit the cached one (and the part with
    drag is not), and so is the pair's own part without drag."""
    from app import compute
    from app.inputs import DEFAULT

    key = DEFAULT.only(*compute.BIFURCATION).replace(e=0.0, strobe_orbits=8)
    es = (0.0, 0.004, 0.011)
    for model in ("note", "exact"):
        k = key.replace(models=(model,))
        off = compute._bifurcation_computed(k, es, True, False)
        thin = k.replace(H=DEFAULT.H * 0.7, atmosphere="ussa1976")
        assert all(np.array_equal(x, y) for x, y in zip(
            compute._bifurcation_computed(thin, es, True, False), off, strict=True))
        on = compute._bifurcation_computed(k, es, True, True)[0]
        assert not np.array_equal(compute._bifurcation_computed(thin, es, True, True)[0], on)
        m = k.mission()
        pair = tm.maps.bifurcation_drag_pair(m.params(), es, 8, m, model=model)
        assert np.array_equal(pair[0].states, off[0]) and np.array_equal(pair[1].states, on)


def test_eigenmode_plots_read_at_the_design_values():
    """The omega-eps_L plot labels the design region's eps_L and the omegas around sqrt(3)
    (explicit log ticks) and draws omega = 1."""
    from bokeh.models import FixedTicker, Span

    from app import compute, plots
    from app.inputs import DEFAULT

    rows = compute.modes_rows(DEFAULT)
    grid, curves = compute.omega_curves(DEFAULT)
    fig = render(plots.omegas(grid, curves, DEFAULT.eps_L, rows))
    assert isinstance(fig.xaxis[0].ticker, FixedTicker)
    assert list(fig.xaxis[0].ticker.ticks) == plots.EPS_L_TICKS
    assert list(fig.yaxis[0].ticker.ticks) == plots.OMEGA_TICKS
    assert [s.location for s in fig.renderers if isinstance(s, Span)] == [1.0]


def test_every_control_has_its_meaning_and_range_written_down():
    """Each control's parameter doc (Panel's tooltip where its widget shows one: the
    selects and toggles; its sliders show none) names what it is, and a numeric one its
    range as the slider's bounds give it."""
    s = DashboardState()
    for name, p in s.param.objects().items():
        if name == "name":
            continue
        assert p.doc and len(p.doc) > 15, name
        bounds = getattr(p, "bounds", None)
        if bounds is not None:
            assert f"{bounds[0]:g}" in p.doc and f"{bounds[1]:g}" in p.doc, name


def test_every_control_shows_its_doc_on_hover():
    """Issue 19 item 8: every control of the sidebar shows its parameter's doc (symbol,
    meaning, range) on hover: as its widget's description, or in a tooltip icon beside it
    (Panel's sliders and checkboxes have no description)."""
    from app.inputs import FIELDS
    from app.main import controls

    s = DashboardState()
    shown = {}
    for part in controls(s):
        for row in part.select(pn.Row):
            icons = [w for w in row if isinstance(w, pn.widgets.TooltipIcon)]
            for w in row:
                if icons and isinstance(w, pn.widgets.Widget) and w is not icons[0]:
                    shown[w.name] = icons[0].value
        for w in part.select(pn.widgets.Widget):
            if getattr(w, "description", None):
                shown[w.name] = w.description
    labels = {s.param[n].label: s.param[n].doc for n in FIELDS}
    assert shown == labels


def test_mission_card_in_si_matches_textbook_values():
    """The card beside the sliders: hanging straight without drag, the tidal tensions are the
    textbook gravity-gradient ones, T2 = 3 n^2 m2 (L1 + L2), T1 = 3 n^2 m1 L1 + T2; the period
    is 2 pi / n; with drag the verdict follows the feasibility sweep's lowest altitude."""
    from app import compute
    from app.inputs import DEFAULT

    inputs = DEFAULT.replace(drag=False, models=("tidal",))
    rows = {label: value for label, value, _ in compute.mission_card(inputs)}
    m = inputs.mission()
    n2 = 3.986004418e14 / (6378.137e3 + m.perigee_altitude) ** 3  # the circular orbit
    t2 = 3 * n2 * m.m1 * m.eps_m * m.length
    t1 = 3 * n2 * m.m1 * m.L1 + t2
    got = [float(x) for x in rows["hanging tensions T1, T2"].split(",")]
    assert got == pytest.approx([t1, t2], abs=0.06)  # printed to 0.1 N
    assert float(rows["orbital period"]) == pytest.approx(2 * np.pi / m.orbital_rate / 60,
                                                          abs=0.06)

    assert "steady pitch alpha1, alpha2 (tidal)" not in rows  # (no drag: hanging straight)
    full = {label: value for label, value, _ in compute.mission_card(DEFAULT)}
    pitch = tm.steady_pitch(dataclasses.replace(DEFAULT.mission(), e=0.0))
    assert full["steady pitch alpha1, alpha2 (tidal)"] == (
        f"{np.degrees(pitch.alpha1):.2f}, {np.degrees(pitch.alpha2):.2f}")
    f = tm.feasibility(DEFAULT.mission(), DEFAULT.model)
    feasible = DEFAULT.probe_altitude >= f.lowest
    verdict = compute.feasibility_verdict(DEFAULT)
    assert verdict.startswith("Feasible" if feasible else "Not feasible")
    assert f"{f.lowest:.0f} km" in verdict


def test_the_mission_card_answers_on_request_and_clears_on_a_release():
    """The card's button adds the steady pitch, the drag budget and the feasibility verdict
    (not computed on a release: they hold the interpreter); a release clears them."""
    from app.views import MissionCard

    s = DashboardState()
    card = MissionCard(state=s)
    card._build()  # (without a server: each job runs at once)
    assert card._verdict.text == "" and card._answer.object == ""
    card._check()
    assert card._verdict.text.startswith(("Feasible at", "Not feasible at"))
    assert "orbiter's drag" in card._answer.object and "steady pitch" in card._answer.object
    s.eps_m = 0.6
    assert card._verdict.text == "" and card._answer.object == ""


def test_fig1_draws_every_chosen_model_and_its_phase_portrait():
    """Issue 19 item 1: a column per chosen model (alpha1, alpha2 vs e, the phase portrait
    at the current e), each holding that model's samples, one legend in all."""
    s = DashboardState(models=["exact", "tidal", "note"], strobe_orbits=10)
    view = BifurcationView(state=s)
    view._build()
    titles = [item.compute().opts["title"].replace("\n", " ") for item in view._items]
    for model in ("exact", "tidal", "note"):
        assert any(t.startswith(f"Fig. 1, {model} model") for t in titles)
        assert any(t.startswith(f"{model}: perigee states at e = ") for t in titles)
    assert "10 perigees" in titles[0]
    legends = [item.compute().opts.get("show_legend", True) for item in view._items]
    assert sum(legends) == 1
    ref = tm.bifurcation(s.inputs().mission().params(), [s.e], 10, model="note")
    portrait = view.phase("note").layers[1].data  # no drag, drawn over with drag
    # the columns share each angle's axis, and it holds every model's samples
    for j in (0, 1):
        shown = [view.angle(m, j) for m in ("exact", "tidal", "note")]
        lims = {p.opts["ylim"] for p in shown}
        assert len(lims) == 1
        lo, hi = lims.pop()
        ys = np.concatenate([layer.data[1] for p in shown for layer in p.layers
                             if layer.kind is hv.Scatter])
        ys = ys[np.isfinite(ys)]
        assert lo < ys.min() and ys.max() < hi
    assert np.allclose(portrait[0], ref.states[0, :, 1] * 180 / np.pi)


def test_a_release_paints_coarse_then_refines_and_a_newer_release_cancels_the_refinement():
    """Issue 19 item 2: a release of Fig. 1 paints its coarse stage first (17 e), then
    refines (the other models coarse, 50 e, then 200 e); a release while it refines stops
    the refinement (its finest stage never paints) and is painted coarse first, then in
    full."""
    import re

    from app import compute
    from app.work import Session
    from tests.test_work import FakeDoc

    s = DashboardState(models=["tidal"], strobe_orbits=12, eps_m=0.53)  # in no cache yet
    doc = FakeDoc()
    view = BifurcationView(state=s, session=Session(doc))
    painted = []

    def record(result):  # what the view would paint (a fake document has no plots)
        title = result[1][0].opts["title"].replace("\n", " ")
        n_e = int(re.search(r"(\d+) e x", title).group(1))
        painted.append((n_e, float(re.search(r"εₘ = ([\d.]+)", title).group(1))))

    view._apply = record
    view._build()
    stages = [compute.BIFURCATION_LEVELS[lv][0] for lv in view.levels]
    assert stages[0] == min(stages) and stages[-1] == max(stages) >= 200
    # every stage but the last painted: the FINE stage is now queued or runs
    doc.run_pending(until=lambda: len(painted) == len(stages) - 1)
    s.eps_m = 0.61
    doc.run_pending(timeout=60, until=lambda: not view.session.busy)
    assert painted == ([(n, 0.53) for n in stages[:-1]] + [(n, 0.61) for n in stages])


@pytest.mark.slow
@pytest.mark.parametrize("change", [{"probe_altitude": 90.0}, {"youngs_modulus": 1.0}])
def test_an_in_range_control_the_lumped_tether_cannot_follow_says_so_in_words(change):
    """Issue 30 item 6: at the sliders' ends the lumped chain cannot be integrated (dense
    air at 90 km; a 1 GPa tether goes slack and folds; more steps do not help there). The
    Beyond the Note tab says what the model cannot do, naming no option the dashboard does
    not have (it used to advise "steps per orbit")."""
    from app import compute
    from app.inputs import DEFAULT

    inputs = DEFAULT.replace(**change)
    s = DashboardState()
    assert all(s.param[n].bounds[0] <= v <= s.param[n].bounds[1] for n, v in change.items())
    with pytest.raises(tm.IntegrationError) as info:
        compute.lumped(inputs)
    text = str(info.value)
    assert "cannot be followed" in text and "rigid models" in text
    assert "steps" not in text.replace("implicit steps", "")


@given(st.lists(st.text(st.sampled_from("abε₁ =.|"), min_size=1, max_size=30), min_size=1,
                max_size=12), st.text(st.sampled_from("Fig 9."), max_size=30),
       st.integers(10, 90))
def test_a_wrapped_title_keeps_its_words_within_the_line_length(parts, headline, chars):
    """wrap_title only turns spaces into line breaks, and every line is within ``chars``
    unless it is a single word longer than that."""
    text = (f"{headline}: " if headline else "") + ", ".join(parts)
    wrapped = wrap_title(text, chars)
    assert wrapped.replace("\n", " ") == text
    for line in wrapped.split("\n"):
        assert len(line) <= chars or " " not in line


def _drawn(result) -> list:
    """What a stage's result shows in words: each plot's title, each text (KEEP and an
    exception by name)."""
    from app.live import KEEP

    return [v.opts.get("title") if isinstance(v, Plot) else "KEEP" if v is KEEP
            else repr(v) if isinstance(v, Exception) else v for v in result[1]]


@pytest.mark.parametrize("cls", VIEWS, ids=lambda c: c.__name__)
def test_a_stage_draws_the_values_of_the_release_that_queued_it(cls):
    """Issue 30 item 4: a stage's plots, titles and texts are those of the controls when
    its release queued it, however the controls move while it computes (a title once
    stated one release's eps_m over another's data)."""
    s = DashboardState()
    view = cls(state=s)
    view.build()
    released, lv = s.inputs(), view.levels[0]
    drawn = _drawn(view._stage(lv, released, True)())
    assert any(isinstance(t, str) and t != "KEEP" for t in drawn)
    with param.parameterized.discard_events(s):  # the controls move on, unwatched
        s.param.update(**{n: v for n, v in NON_DEFAULT.items() if n in cls.data})
    assert s.inputs() != released
    assert _drawn(view._stage(lv, released, True)()) == drawn


def _content(v):
    """A stage's value in comparable form: a plot's title and every layer's data, arrays
    by their bytes (NaN as NaN), an exception by name."""
    if isinstance(v, Plot):
        return (v.opts.get("title"), [(layer.kind, _content(layer.data)) for layer in v.layers])
    if isinstance(v, np.ndarray):
        return (v.shape, str(v.dtype), np.nan_to_num(v).tobytes() if v.dtype.kind == "f"
                else repr(v.tolist()))
    if isinstance(v, list | tuple):
        return [_content(x) for x in v]
    if isinstance(v, dict):
        return sorted((k, _content(x)) for k, x in v.items())
    return repr(v)


@pytest.mark.slow
@pytest.mark.parametrize("more", [{}, {"atmosphere": "exponential", "drag": True}],
                         ids=["ussa1976", "exponential-drag"])
def test_a_result_keyed_by_its_fields_is_the_result_at_every_field(monkeypatch, more):
    """Issue 28 item 1: each cached result of app.compute is keyed by
    ``Inputs.only(names)``, which sets every other field to its default; a result that
    depends on a field missing from its names would be computed at that field's default,
    and its view would never redraw for it. At inputs where every field differs from its
    default, every view's first stage draws the same with the keys as with the keys left
    whole (``only`` returning the inputs as they are). Twice: with the standard atmosphere
    and no drag, then with the exponential one (its scale height H read) and drag."""
    from app import compute
    from app.inputs import Inputs

    s = DashboardState()
    s.param.update(**{**NON_DEFAULT, **more})
    inputs, views = s.inputs(), [cls(state=s) for cls in VIEWS]
    assert all(getattr(inputs, n) != getattr(Inputs(), n) for n in NON_DEFAULT if n not in more)
    for view in views:
        view.build()

    def drawn() -> list:
        for v in vars(compute).values():  # computed afresh at each pass
            getattr(v, "cache_clear", lambda: None)()
        return [_content(view._stage(view.levels[0], inputs, True)()[1]) for view in views]

    keyed = drawn()
    monkeypatch.setattr(Inputs, "only", lambda self, *names: self)
    whole = drawn()
    for view, a, b in zip(views, keyed, whole, strict=True):
        assert a == b, type(view).__name__
