"""The served dashboard: HTTP endpoints and a real browser (issue 5)."""

import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np
import pytest

import tethermodel as tm
from app.server import parse

pytestmark = [pytest.mark.browser, pytest.mark.slow]

# Count of the numbers and a weighted sum per column of every Bokeh ColumnDataSource of the
# page (one sum per column, so that small-valued columns such as densities count too):
# changes when any plot's data changes.
FINGERPRINT = """() => {
  if (!window.Bokeh || !Bokeh.documents.length) return null;
  let n = 0;
  const sums = [];
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.type !== 'ColumnDataSource' || !m.data) continue;
    for (const k of Object.keys(m.data)) {
      const col = m.data[k];
      if (!col || typeof col.length !== 'number') continue;
      let sum = 0;
      for (let i = 0; i < col.length; i++) {
        const v = col[i];
        if (typeof v === 'number' && isFinite(v)) { sum += v * (1 + (i % 7)); n += 1; }
      }
      sums.push(sum.toPrecision(12));
    }
  }
  return n ? `${n}:${sums.join(',')}` : null;
}"""


def test_root_and_liveness(server_url):
    with urllib.request.urlopen(server_url + "/liveness", timeout=10) as r:
        assert r.status == 200
    with urllib.request.urlopen(server_url + "/", timeout=60) as r:
        assert r.status == 200 and b"bokeh" in r.read().lower()
    # the About pane's link: the printed Note's errata as plain text
    with urllib.request.urlopen(server_url + "/errata", timeout=10) as r:
        text = r.read().decode()
        assert r.headers["Content-Type"].startswith("text/plain")
        assert "D1" in text and "D16" in text and "Eq. (1)" in text


def test_cli_options():
    assert parse([]).port == 5006
    assert parse(["--port", "8080", "--address", "127.0.0.1"]).address == "127.0.0.1"
    with pytest.raises(SystemExit) as exc:
        parse(["--port", "70000"])
    assert exc.value.code == 2
    assert parse([]).report_resolution == "fine"
    with pytest.raises(SystemExit):
        parse(["--report-resolution", "finest"])


def test_the_report_process_draws_at_the_servers_report_resolution(monkeypatch):
    """The report button's process is told the stage of tether-dashboard
    --report-resolution (fine unless asked): the figures' grids it states follow it."""
    from app import compute, report
    from app.inputs import DEFAULT

    calls = []

    def run(argv, **kw):
        calls.append(argv)
        return subprocess.CompletedProcess(argv, 0, b"<html>", b"")

    monkeypatch.setattr(report.subprocess, "run", run)
    for name, level in compute.RESOLUTIONS.items():
        monkeypatch.setattr(report.Reports, "level", level)
        report._report_html.cache_clear()
        assert report.report_bytes(DEFAULT).read() == b"<html>", name
        assert calls[-1][-1] == str(level)


def _open(browser, url):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.goto(url)
    page.wait_for_function(FINGERPRINT, timeout=60_000)
    page.wait_for_timeout(500)
    return page


def nudge_slider(page, index: int = 0) -> None:
    """Press ArrowRight on sidebar slider ``index`` (one release: one value_throttled event)
    until the slider moves: a key press can get lost while the page re-renders."""
    handle = page.locator("#sidebar .noUi-handle").nth(index)
    for _ in range(5):
        before = handle.locator(".noUi-tooltip").text_content()
        handle.focus()
        handle.press("ArrowRight")
        for _ in range(10):
            if handle.locator(".noUi-tooltip").text_content() != before:
                return
            page.wait_for_timeout(50)
    raise AssertionError(f"slider {index} does not move")


def _wait_change(page, before, timeout=30_000):
    page.wait_for_function(f"(b) => {{ const f = ({FINGERPRINT})(); return f && f !== b; }}",
                           arg=before, timeout=timeout)


def test_slider_redraws_plots_and_updates_url(server_url, browser):
    page = _open(browser, server_url + "/")
    before = page.evaluate(FINGERPRINT)
    nudge_slider(page)
    _wait_change(page, before)
    page.wait_for_function("() => window.location.search.includes('eps_m=0.51')",
                           timeout=10_000)
    page.close()


def test_dragging_a_slider_recomputes_only_on_release(server_url, browser):
    """While the mouse holds a slider the handle moves but nothing is recomputed (the
    plots and the URL stay, and the app is never flagged busy); the release redraws."""
    page = _open(browser, server_url + "/")
    handle = page.locator("#sidebar .noUi-handle").first
    tip = handle.locator(".noUi-tooltip")
    before, shown = page.evaluate(FINGERPRINT), tip.text_content()
    url = page.evaluate("() => window.location.search")
    assert "eps_m=0.5&" in url
    page.evaluate(BUSY_SEEN)
    box = handle.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for dx in (10, 20, 30, 40):
        page.mouse.move(x + dx, y, steps=3)
        page.wait_for_timeout(400)
    assert tip.text_content() != shown  # the handle follows the mouse
    assert page.evaluate(FINGERPRINT) == before
    assert page.evaluate("() => window.location.search") == url
    assert page.evaluate("() => window.__busy") is False
    page.mouse.up()
    _wait_change(page, before)
    page.wait_for_function("(u) => window.location.search !== u", arg=url, timeout=10_000)
    page.close()


def test_bad_url_value_shows_message_and_serving_continues(server_url, browser):
    page = _open(browser, server_url + "/?eps_L=-1&e=abc&eps_m=0.4")
    # Panel renders into shadow DOM: locators pierce it, inner_text does not
    page.get_by_text("eps_L must be a number in [0.005, 0.5]").wait_for(timeout=10_000)
    page.get_by_text("e must be a number in [0.0, 0.1]").wait_for(timeout=10_000)
    page.get_by_text("mass ratio εₘ = m₂/m₁: 0.40").wait_for(timeout=10_000)
    page.close()
    good = _open(browser, server_url + "/")
    assert good.get_by_text("must be a number").count() == 0
    good.close()


def test_sessions_are_independent(server_url, browser):
    a = _open(browser, server_url + "/")
    b = _open(browser, server_url + "/")
    fb = b.evaluate(FINGERPRINT)
    fa = a.evaluate(FINGERPRINT)
    nudge_slider(a)
    _wait_change(a, fa)
    b.wait_for_timeout(1500)
    assert b.evaluate(FINGERPRINT) == fb
    assert "eps_m=0.51" not in b.evaluate("() => window.location.search")
    a.close()
    b.close()


def test_dockerfile_runs_the_readme_serve_command():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    readme = (root / "README.md").read_text()
    assert "\n    bash scripts/serve\n" in readme
    cmd = [ln for ln in (root / "Dockerfile").read_text().splitlines() if ln.startswith("CMD")]
    assert cmd == ['CMD ["bash", "scripts/serve", "--address", "0.0.0.0"]']
    assert "tether-dashboard" in (root / "scripts" / "serve").read_text()


def test_ten_simultaneous_sessions(server_url, browser):
    ctxs = [browser.new_context() for _ in range(10)]
    pages = []
    for c in ctxs:
        p = c.new_page()
        p.goto(server_url + f"/?eps_m={0.3 + 0.05 * len(pages):.2f}", wait_until="commit")
        pages.append(p)
    prints = set()
    for p in pages:
        p.wait_for_function(FINGERPRINT, timeout=90_000)
        prints.add(p.evaluate(FINGERPRINT))
    assert len(prints) == 10  # ten different mass ratios, ten different views
    for c in ctxs:
        c.close()
    with urllib.request.urlopen(server_url + "/liveness", timeout=10) as r:
        assert r.status == 200


def _sessions(server_url) -> dict:
    """The server's ``/sessions``: states alive, jobs queued or running."""
    import json

    with urllib.request.urlopen(server_url + "/sessions", timeout=30) as r:
        return json.load(r)


def _live_states(server_url) -> int:
    return _sessions(server_url)["states"]


def _wait_live_states(server_url, n: int, timeout: float = 60) -> int:
    deadline = time.time() + timeout
    while (live := _live_states(server_url)) != n and time.time() < deadline:
        time.sleep(1)
    return live


def test_closed_sessions_free_their_memory(server_url, browser):
    """Issues 5 and 30 (item 5): per-session memory is released within seconds when a
    session closes, on every tab, stages running. Every session has one DashboardState,
    which holds its views and plots; /sessions counts those still alive. The earlier tests
    closed all their pages, so their sessions must be freed too. First the case that
    failed: the only session, closed while Fig. 2 refines (a stage stopped by the close
    returned its Cancelled exceptions as results, and the callback that would have
    dropped them, queued on the destroyed document, kept the state alive: 45 s and
    more); then one session per tab, closed together."""
    from app.views import VIEWS, MapView

    assert _wait_live_states(server_url, 0) == 0
    for views in ([MapView], VIEWS):
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        pages = [ctx.new_page() for _ in views]
        for k, (p, view) in enumerate(zip(pages, views, strict=True)):
            p.goto(server_url + f"/?eps_L={0.1 + 0.01 * k:.2f}")
            p.wait_for_function(FINGERPRINT, timeout=60_000)
            p.get_by_text(view.title, exact=True).first.click()
        pages[0].wait_for_timeout(3000)
        for p in pages:  # eps_m: releases whose stages still run when the pages close
            nudge_slider(p, 0)
        pages[0].wait_for_timeout(1500)
        # one state per page, waited for: in one whole-suite run on a slower machine one
        # more state was alive at the first look (not reproduced alone, cause not found; a
        # state that stays alive still fails here)
        assert _wait_live_states(server_url, len(views), timeout=20) == len(views)
        ctx.close()
        # Bokeh destroys a session SESSION_CLEANUP_MS after its connection closed, checked
        # as often (4 s at most); a stage stops at its next check()
        assert _wait_live_states(server_url, 0, timeout=20) == 0, views


def test_hidden_tab_catches_up_when_shown(server_url, browser):
    page = _open(browser, server_url + "/")
    drag = page.locator(".bk-tab", has_text="Drag").first
    drag.click()
    page.get_by_text("local scale height 10.0 km").wait_for(timeout=30_000)
    before = page.evaluate(FINGERPRINT)
    page.locator(".bk-tab", has_text="Time histories").first.click()
    page.wait_for_timeout(1500)
    nudge_slider(page, 3)  # H: 10 -> 10.5 km while the drag view is hidden
    page.wait_for_timeout(2000)
    drag.click()
    page.get_by_text("local scale height 10.5 km").wait_for(timeout=30_000)
    _wait_change(page, before)
    page.close()


# Every drawn figure's title on screen: (tab text, title, its widest line as the browser
# lays it out in the figure's own font [px], the room from the frame's left edge to the
# toolbar [px]); the width measured on a hidden span styled as the title, inside the
# figure's shadow root so that the theme's font variables resolve as they do for the title
TITLES = """() => {
  const out = [];
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.type !== 'Figure' || !m.title || !m.title.text) continue;
    const v = Bokeh.index.find_one(m);
    if (!v || !v.el.isConnected || v.el.getBoundingClientRect().width === 0) continue;
    const t = m.title, host = v.shadow_el || v.el;
    const span = document.createElement('span');
    span.style.cssText = 'position:absolute;visibility:hidden;white-space:pre;' +
      `font-family:${t.text_font};font-size:${t.text_font_size};font-weight:${t.text_font_style}`;
    host.appendChild(span);
    let w = 0;
    for (const line of t.text.split('\\n')) {
      span.textContent = line;
      w = Math.max(w, span.getBoundingClientRect().width);
    }
    span.remove();
    const tb = Bokeh.index.find_one(m.toolbar);
    const bar = tb && tb.el ? tb.el.getBoundingClientRect().width : 0;
    out.push([t.text, w, v.el.getBoundingClientRect().width - v.frame.bbox.left - bar]);
  }
  return out;
}"""


def test_every_title_fits_its_figure_at_1280_px(server_url, browser):
    """Issue 27: at a 1280 px wide window every figure's title, on every tab, is readable
    in full: each of its lines (plots.wrap_title) fits between the frame's left edge and
    the toolbar, measured in the browser in the title's own font."""
    from app.views import VIEWS

    page = browser.new_page(viewport={"width": 1280, "height": 1000})
    page.goto(server_url + "/")
    page.wait_for_function(FINGERPRINT, timeout=60_000)
    seen = 0
    for view in VIEWS:
        page.locator(".bk-tab", has_text=view.title).first.click()
        # the tab drawn in full, its finest stage's titles (the longest: they state their
        # grid) shown: the same titles in two looks 1.5 s apart and no job on the server at
        # either (between two stages there is no job only while the first's result waits
        # for the event loop, under a second), however long the stages take
        titles, idle, deadline = None, False, time.time() + 300
        while True:
            page.wait_for_timeout(1500)
            now, was_idle, idle = page.evaluate(TITLES), idle, not _sessions(server_url)["jobs"]
            if now and now == titles and idle and was_idle:
                break
            assert time.time() < deadline, f"{view.title} was never drawn in full"
            titles = now
        for text, width, room in titles:
            assert width <= room, f"{view.title}: {text!r} is {width:.0f} px in {room:.0f}"
        seen += len(titles)
    assert seen >= 20
    page.close()


BUSY = """() => [...Bokeh.documents[0].all_models]
  .filter(m => m.type === 'panel.models.markup.HTML' && (m.css_classes || []).includes('loader'))
  .some(m => m.css_classes.includes('spin'))"""


# records in window.__busy whether the header's busy indicator is ever switched on
BUSY_SEEN = """() => {
  window.__busy = false;
  for (const doc of Bokeh.documents) doc.on_change((ev) => {
    const c = (ev.model && ev.attr === 'css_classes' && ev.model.css_classes) || [];
    if (c.includes('loader') && c.includes('spin')) window.__busy = true;
  });
}"""

# the busy spinner's turning segment, as the browser styles it: [animation, its delay]
SPIN_STYLE = """() => {
  const host = document.querySelector('.loader.spin');
  const div = host && host.shadowRoot && host.shadowRoot.querySelector('div');
  if (!div) return null;
  const st = getComputedStyle(div, '::after');
  return [st.animationName, st.animationDelay];
}"""


def test_busy_indicator_spins_while_a_release_computes(server_url, browser):
    """The header's spinner shows while a release's first stage computes (the lumped
    tether's run, a second or so: one stage), and turns once it has been busy for 0.5 s
    (the redraw target; app.main.busy_spinner)."""
    page = _open(browser, server_url + "/")
    page.locator(".bk-tab", has_text="Beyond the Note").first.click()
    page.wait_for_timeout(1000)
    page.wait_for_function(f"() => !({BUSY})()", timeout=120_000)
    before = page.evaluate(FINGERPRINT)
    nudge_slider(page)
    page.wait_for_function(BUSY, polling=20, timeout=10_000)
    assert page.wait_for_function(SPIN_STYLE, polling=20, timeout=10_000).json_value() == [
        "spin", "0.5s"]
    _wait_change(page, before)
    page.wait_for_function(f"() => !({BUSY})()", timeout=30_000)
    page.close()


def test_the_report_builds_off_the_loop_and_downloads(server_url, browser, tmp_path):
    """The report button's work (minutes: every figure, the feasibility sweeps, the claims,
    the design search) runs off the loop, in a process of its own that a worker thread
    waits for: while page A's report builds, page B's slider release is redrawn, B's new
    panes fetch nothing outside the server, and A then receives the whole report as a
    file."""
    a = _open(browser, server_url + "/?eps_m=0.37")  # inputs no earlier report used
    b = _open(browser, server_url + "/")
    requests: list[str] = []  # B's, while A's report builds (its save once switched
    b.on("request", lambda r: requests.append(r.url))  # every page's styles to a CDN)
    before = b.evaluate(FINGERPRINT)
    # (a bound on a hang: the report's build, in a process of its own, takes 150-250 s
    # here, its design section's checks about 35 s of it)
    with a.expect_download(timeout=600_000) as download:
        a.get_by_text("Review report (HTML)").click()
        nudge_slider(b)
        _wait_change(b, before)
        assert not download.is_done()  # B was redrawn while A's report was still building
        for title in ("Eigenmodes", "Drag", "Design"):  # new panes on B meanwhile
            b.get_by_text(title, exact=True).first.click()
            b.wait_for_timeout(1000)
    host = server_url.split("//")[1].split("/")[0]
    assert not [u for u in requests if not u.startswith(("data:", "blob:"))
                and u.split("//")[1].split("/")[0] != host]
    path = tmp_path / "report.html"
    download.value.save_as(path)
    text = path.read_text()
    assert "Where the Note" in text and "Feasibility" in text and len(text) > 100_000
    a.close()
    b.close()


def test_the_page_needs_nothing_outside_the_server(server_url, browser):
    """Every script, style and font comes from the dashboard itself (an air-gapped review
    room reaches nothing else): no request leaves the server while the page opens and
    every tab is shown."""
    page = browser.new_page()
    requests = []
    page.on("request", lambda r: requests.append(r.url))
    page.goto(server_url + "/")
    page.locator(".bk-Figure, .bk-Canvas, canvas").first.wait_for(timeout=60_000)
    from app.views import VIEWS

    for view in VIEWS[1:]:
        page.get_by_text(view.title, exact=True).first.click()
        page.wait_for_timeout(1500)
    host = server_url.split("//")[1].split("/")[0]
    outside = [u for u in requests if not u.startswith(("data:", "blob:"))
               and u.split("//")[1].split("/")[0] != host]
    assert requests and not outside, outside
    page.close()


def test_a_page_is_built_with_the_servers_own_stylesheets():
    """The air gap from the first model on: every stylesheet of a freshly built page names
    the server's copy before Panel renders the page (which patched only the models attached
    by then; a model built or attached later could keep Panel's CDN address)."""
    from bokeh.document import Document
    from bokeh.models import ImportedStyleSheet
    from panel.io.resources import CDN_DIST
    from panel.io.state import set_curdoc

    from app.main import create_app

    doc = Document()
    with set_curdoc(doc):
        create_app()
    urls = [m.url for m in doc.models if isinstance(m, ImportedStyleSheet)]
    assert urls and not [u for u in urls if u.startswith(CDN_DIST)]


@pytest.mark.parametrize("local", [False, True])
def test_a_model_restyled_outside_every_document_leaves_the_page_local(monkeypatch, local):
    """The air gap under Panel's fallback: a pane whose model no document holds, changed
    while a session's page is the current document, had Panel patch the stylesheets that
    the page's models share to its CDN (loading.css and markdown.css, as a browser test
    once saw). With the server's patch (``local``) the page keeps the server's copies;
    without it the same steps put the CDN in the page (the fault the patch is for; a
    Panel without it skips that case)."""
    import panel as pn
    from bokeh.document import Document
    from bokeh.models import ImportedStyleSheet
    from panel import reactive
    from panel.io import resources
    from panel.io.state import set_curdoc

    from app.main import create_app
    from app.server import serve_stylesheets_locally

    for module in (resources, reactive):  # (restored after the test)
        monkeypatch.setattr(module, "patch_stylesheet", module.patch_stylesheet)
    if local:
        serve_stylesheets_locally()
    doc = Document()
    with set_curdoc(doc):
        create_app()
        outside = pn.pane.Markdown("outside")
        outside.get_root(Document())  # a root no document holds
        outside.object, outside.loading = "restyled", True
    cdn = [m.url for m in doc.models if isinstance(m, ImportedStyleSheet)
           and m.url.startswith(resources.CDN_DIST)]
    if not local and not cdn:
        pytest.skip("this Panel no longer falls back to its CDN: the server's patch can go")
    assert not cdn if local else cdn


WARM_THEN_VIEWS = """
import json, sys
import numba
from app import compute as c, server
from app.inputs import Inputs

def kernels():
    return {f"{name}.{k}": len(d.signatures) for name, m in list(sys.modules.items())
            if name.startswith("tethermodel") for k, d in vars(m).items()
            if isinstance(d, numba.core.registry.CPUDispatcher)}

server.warm()
warmed, i = kernels(), Inputs()
for model in i.models:
    c.history(i, model)
c.lumped(i), c.lumped_steady(i), c.lumped_modes(i), c.drag_summary(i), c.feasibility(i)
c.bifurcation(i, level=0), c.parameter_map(i, level=0), c.design(i, level=0)
after = kernels()
print(json.dumps({"warmed": sorted(k for k, n in warmed.items() if n),
                  "new": {k: (warmed.get(k, 0), n) for k, n in after.items()
                          if warmed.get(k, 0) != n}}))
"""


def test_the_server_compiles_every_kernel_before_serving():
    """A numba compile cannot stop at a stage's check(): a kernel first compiled by a
    release held that stage (the lumped tether's: 30 s on a fresh checkout) and kept a
    closed session alive as long. After the server's warm-up, the views' results at the
    defaults (each view's first stage) add no kernel signature, in a fresh interpreter."""
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", WARM_THEN_VIEWS], capture_output=True,
                         text=True, timeout=600, check=True).stdout
    found = json.loads(out.strip().splitlines()[-1])
    assert found["new"] == {}
    # (not vacuous: the batch engine's and the lumped tether's kernels were compiled)
    assert {"tethermodel.engine._run", "tethermodel.lumped.stepper.run_steps",
            "tethermodel.lumped.stepper.statics"} <= set(found["warmed"])


def test_the_study_view_in_the_browser(browser, tmp_path):
    """tether-dashboard --studies DIR: the Study tab maps a stored study, and a click on a
    cell draws that case's time history below it."""
    from tests.serving import running_server

    tm.study({"eps_m": [0.3, 0.6, 0.9], "e": [0.0, 0.01]}, 5, store=tmp_path / "s.zarr")
    with running_server("--studies", str(tmp_path)) as url:
        page = _open(browser, url + "/")
        page.get_by_text("Study", exact=True).first.click()
        deadline = time.time() + 30
        while page.locator(".bk-Canvas").count() != 1:  # the map: the shown tab's figure
            assert time.time() < deadline, "the study's map was not drawn"
            page.wait_for_timeout(200)
        page.wait_for_timeout(500)
        box = page.locator(".bk-Canvas").first.bounding_box()
        page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
        page.get_by_text("eps_m = 0.6").first.wait_for(timeout=30_000)
        page.close()


# every figure of the page: its title (its lines joined), its legend's listed labels and,
# per glyph, the count of finite numbers in its y column (a quad mesh: its value column)
FIGURES = """() => {
  const out = [];
  const finite = (col) => {
    let n = 0;
    if (col) for (let i = 0; i < col.length; i++) if (isFinite(col[i])) n += 1;
    return n;
  };
  for (const doc of Bokeh.documents) for (const m of doc.all_models) {
    if (m.type !== 'Figure') continue;
    const glyphs = m.renderers.filter((r) => r.data_source).map((r) => {
      const data = r.data_source.data, cols = Object.keys(data);
      if (r.glyph.type === 'Image') return finite(data.image[0]);
      return finite(data[r.glyph.type === 'Quad' ? cols[2] : cols[1]]);
    });
    const labels = [];
    for (const side of [m.center, m.right, m.left, m.above, m.below])
      for (const c of side || []) if (c.type === 'Legend') for (const it of c.items)
        if (it.visible) labels.push(it.label.value);
    out.push({title: m.title ? m.title.text.replaceAll('\\n', ' ') : '', labels, glyphs});
  }
  return out;
}"""


def test_every_view_draws_data_for_each_chosen_model(server_url, browser):
    """Issue 19: in the browser, each tab's plots hold data for every chosen model (three
    here): the histories and the lumped tab list each model and draw its curve, Fig. 1 has
    a titled column per model with samples, Fig. 2 four maps full of values, the eigenmodes
    each model's chain."""
    models = ("exact", "tidal", "note")
    page = _open(browser, server_url + "/?models=" + ",".join(models) + "&strobe_orbits=20"
                 "&orbits=3")
    from app.views import VIEWS

    def figures(prefix: str, count: int) -> list:
        deadline = time.time() + 120
        while time.time() < deadline:
            shown = [f for f in page.evaluate(FIGURES) if f["title"].startswith(prefix)]
            if len(shown) >= count and all(any(f["glyphs"]) for f in shown):
                return shown
            page.wait_for_timeout(250)
        raise AssertionError(f"no data in {prefix!r}: {shown}")

    for view in VIEWS:
        page.locator(".bk-tab", has_text=view.title).first.click()  # (not the drag toggle)
        if view.title == "Time histories":
            for f in figures("α", 3):
                assert set(models) <= set(f["labels"]) and all(f["glyphs"][:3])
        elif view.title == "Eigenmodes":
            chain = figures("mode 2", 1)[0]
            assert set(models) <= set(chain["labels"]) and all(chain["glyphs"])
        elif view.title.startswith("Bifurcation"):
            for model in models:  # (its first stage draws the first model, then the others)
                # (samples as markers, or at the finest stage as an image's cells)
                assert sum(figures(f"Fig. 1, {model} model", 1)[0]["glyphs"]) > 0
                assert figures(f"{model}: perigee states", 1)[0]["glyphs"][0] > 0
        elif view.title.startswith("Parameter map"):
            for f in figures("Fig. 2, exact model", 4):  # every cell a value or tumbled
                cells, tumbled, _current = f["glyphs"]
                assert cells + tumbled == 50 * 50 and cells > 0
        elif view.title == "Beyond the Note":
            for j in "₁₂":
                f = figures(f"α{j}: lumped", 1)[0]
                assert set(models) | {"lumped"} <= set(f["labels"]) and all(f["glyphs"][:4])
        elif view.title == "Design":  # each design a square of its verdict's colour
            region = figures("Design region", 1)[0]  # (a slice of a stage's n x n x n grid)
            assert sum(region["glyphs"][:-2]) in (4 * 4, 8 * 8, 12 * 12)
            assert any(x == "feasible" or x.startswith("fails") for x in region["labels"])
        else:  # the drag view: the density profile
            assert figures("probe 1", 1)[0]["glyphs"][0] > 0
    page.close()


def _fig1_panels(doc) -> list[tuple[str, bytes]]:
    """(title, what it draws) of each Fig. 1 alpha1 panel of ``doc``, the title's line
    breaks undone: every alpha1 sample of its scatters (finite only, sorted, as float64
    bytes) and its image's classes (float64 bytes: NaN where no sample falls)."""
    out = []
    for fig in doc.models:
        if type(fig).__name__ != "figure" or fig.title is None:
            continue
        title = str(fig.title.text).replace("\n", " ")
        if title.startswith("Fig. 1,"):
            sources = [getattr(r, "data_source", None) for r in fig.renderers]
            y = np.concatenate([np.asarray(d.data["alpha1"], float)
                                for d in sources if "alpha1" in getattr(d, "data", {})])
            image = next(np.asarray(d.data["image"][0], float) for d in sources
                         if "image" in getattr(d, "data", {}))
            out.append((title, np.sort(y[np.isfinite(y)]).tobytes() + image.tobytes()))
    return out


def _fig1_drawn(base, title: str) -> tuple[int, bytes]:
    """What a Fig. 1 alpha1 panel with ``title`` draws (as :func:`_fig1_panels` reads it),
    computed here: the perigees per e and the samples and image of the model, stage (its
    count of e) and mass ratio the title states, every other input ``base``'s."""
    import re

    from app import compute, plots

    m = re.match(rf"Fig\. 1, ([\w-]+) model, from rest: (\d+) e x (\d+) perigees, "
                 rf"{plots.EPS_M} = ([0-9.e+-]+),", title)
    assert m, title
    model, n_e, eps_m = m[1], int(m[2]), float(m[4])
    level = [n for n, _, _ in compute.BIFURCATION_LEVELS].index(n_e)
    inputs = base.replace(eps_m=eps_m)
    data = compute.bifurcation(inputs.replace(models=(model,)), level=level)
    # (the finest stage's image spans the axis the models share; a coarser stage draws
    # none, whatever the axis)
    ylim = plots.fig1_ylim([compute.bifurcation(inputs.replace(models=(k,)), level=level)
                            for k in base.models], 0)
    plot = plots.bifurcation(data, 0, inputs.e, ylim=ylim)
    y = np.concatenate([np.asarray(layer.data[1], float) for layer in plot.layers
                        if layer.kind.__name__ == "Scatter"])
    image = next(np.asarray(layer.data[2], float) for layer in plot.layers
                 if layer.kind.__name__ == "Image")
    return (data[False][1].shape[1] - 1,
            np.sort(y[np.isfinite(y)]).tobytes() + image.tobytes())


def test_a_title_states_the_data_it_is_drawn_over_under_load():
    """Issue 30 (item 4): a panel's title and its data change in one push, so that a
    title's stage and values are those of the data drawn. Three users of one server
    release the mass ratio every 0.1-0.3 s for 10 s on Fig. 1 (two models, 60 perigees;
    the stages' 17, 50 and 200 e, the last drawn as images); every 0.2 s each user's
    document is read between two of the server's messages, and every Fig. 1 panel seen
    must draw exactly the samples (and image) that its title's model, stage and mass ratio
    give, computed here (with the title and the data pushed apart, this failed). When
    every job is done, each panel states its user's last mass ratio at the finest stage
    (every view caught up)."""
    import random
    import secrets

    from app import compute
    from app.inputs import Inputs
    from tests.serving import User, running_server

    # (60 perigees: the finest stage is drawn as images, the coarser ones as scatters)
    secret, query = secrets.token_urlsafe(32), "strobe_orbits=60&models=tidal,exact"
    base = Inputs().replace(strobe_orbits=60, models=("tidal", "exact"))
    seen: set[tuple[str, bytes]] = set()
    depth = sys.getrecursionlimit()
    # Bokeh's client handles each message one coroutine deeper than the last
    sys.setrecursionlimit(20_000)
    try:
        with running_server(env={"BOKEH_SECRET_KEY": secret}) as url:
            users = [User(url, secret, query) for _ in range(3)]
            for u in users:  # (in a thread: Playwright's loop may run in this one)
                opening = threading.Thread(target=u.open)
                opening.start()
                opening.join()
                u.show("fig1")
            stop = time.time() + 10

            def act(u, seed):
                rng = random.Random(seed)
                while time.time() < stop:
                    u.release("fig1", rng)
                    time.sleep(rng.uniform(0.1, 0.3))

            threads = [threading.Thread(target=act, args=(u, k)) for k, u in enumerate(users)]
            for t in threads:
                t.start()
            while any(t.is_alive() for t in threads):
                for u in users:
                    seen.update(u.on_loop(lambda u=u: _fig1_panels(u.doc)))
                time.sleep(0.2)
            for t in threads:
                t.join()
            deadline = time.time() + 300
            while _sessions(url)["jobs"] and time.time() < deadline:
                time.sleep(0.5)
            last = [u.on_loop(lambda u=u: (_fig1_panels(u.doc), next(
                m.value for m in u.doc.models if type(m).__name__ == "Slider"
                and str(m.title).startswith("mass ratio")))) for u in users]
            for u in users:
                u.close()
    finally:
        sys.setrecursionlimit(depth)
    for panels, _ in last:
        seen.update(panels)
    assert len({title for title, _ in seen}) > 2  # (the load drew panels of several values)
    for title, samples in seen:
        perigees, expected = _fig1_drawn(base, title)
        assert f"x {perigees} perigees" in title and samples == expected, title
    fine = compute.BIFURCATION_LEVELS[compute.FINE][0]
    for panels, eps_m in last:
        assert len(panels) == 2, panels  # one alpha1 panel per model
        for title, _ in panels:
            assert f"{fine} e x 60 perigees" in title and f"= {eps_m:g}," in title, title
