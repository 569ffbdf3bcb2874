"""A shared link or a crowd never breaks the dashboard (issue 14): malformed queries, script
injection, session ids, websocket origins, one session's work invisible to another."""

import json
import secrets
import urllib.error
import urllib.parse
import urllib.request

import pytest

from tests.serving import pull_signed, running_server
from tests.test_server import FINGERPRINT, nudge_slider

pytestmark = pytest.mark.slow

SECRET = secrets.token_urlsafe(32)

# items 2-4 of the issue, and more of the same kinds
MALFORMED = ["eps_m=true", "orbits=true", "alpha1_0=true", "e=" + "-" * 3000,
             "eps_L=%20" + "[" * 3000, "foo=%C2%B2", "eps_m=%C2%B2", "orbits=%E2%91%A0",
             "e=" + "1" * 120, "e=" + "1" * 5000, "models=note,note", "overlays=eq5,eq5",
             "models=[]", "eps_m=0.4&eps_m=0.6", "H=" + "9" * 100_000, "a=?b&c=%ZZ%",
             'models=["note",{"x":1}]', "%FF%FE=%00%01", "eps_L=1e999"]
REFUSED = ["eps_m", "orbits", "alpha1_0", "e", "eps_L", "unknown", "eps_m", "orbits", "e",
           "e", "models", "overlays", "models", "eps_m", "H", "unknown", "models", "unknown",
           "eps_L"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """A server whose secret the tests know (to sign session ids) and whose log they read."""
    log = tmp_path_factory.mktemp("log") / "server.log"
    with running_server(env={"BOKEH_SECRET_KEY": SECRET}, log_path=log) as url:
        yield url, log


def _get(url: str):
    class NoRedirect(urllib.request.HTTPRedirectHandler):
        def redirect_request(self, *args):
            return None

    opener = urllib.request.build_opener(NoRedirect)
    try:
        with opener.open(url, timeout=60) as r:
            return r.status, r.read().decode(errors="replace"), r.headers
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode(errors="replace"), exc.headers


def _pull(url: str, query: str = "", signed: bool = True):
    """A client session on ``url``, its id signed with the server's secret (or forged)."""
    return pull_signed(url, SECRET if signed else secrets.token_urlsafe(32), query)


def _alert(doc) -> str:
    texts = [m.text for m in doc.models if type(m).__name__ == "Div"
             and str(m.text).startswith("Ignored URL values")]
    return texts[0] if texts else ""


@pytest.mark.parametrize("query, name", list(zip(MALFORMED, REFUSED, strict=True)))
def test_a_malformed_query_gives_the_page_with_the_refused_values(server, query, name):
    url, log = server
    code, body, _ = _get(f"{url}/?{query}")
    assert code == 200 and "Traceback" not in body and "site-packages" not in body
    assert "/work/" not in body and "File \"" not in body
    session = _pull(url, query)
    try:
        alert = _alert(session.document)
        assert alert and any(line.startswith(name) for line in alert.splitlines()[1:]), alert
        shown = [m for m in session.document.models if type(m).__name__ == "Div"
                 and m.text == alert]
        assert all(m.render_as_text for m in shown)  # shown as text, never as markup
    finally:
        session.close()
    assert "Traceback" not in log.read_text()


def test_a_good_query_shows_no_alert(server):
    session = _pull(server[0], "eps_m=0.4&models=tidal,exact")
    try:
        assert _alert(session.document) == ""
    finally:
        session.close()


def test_a_link_with_a_session_id_opens_a_new_session_with_the_same_view(server):
    url, _ = server
    sid = "linked-session-id-1234"  # (long enough that no random token holds it by chance)
    code, _, headers = _get(f"{url}/?bokeh-session-id={sid}&eps_m=0.4&e=0.02")
    assert code == 302 and headers["Location"] == "/?eps_m=0.4&e=0.02"
    code, body, _ = _get(url + headers["Location"])
    assert code == 200 and sid not in body


def test_a_forged_session_id_is_refused_without_a_traceback(server):
    url, log = server
    with pytest.raises(OSError):
        _pull(url, signed=False)
    code, _, _ = _get(url + "/liveness")
    assert code == 200 and "Traceback" not in log.read_text()
    assert "websocket refused" in log.read_text()


def test_a_websocket_from_another_origin_is_refused(server):
    """Only the origins of the address served (and --allow-websocket-origin) may connect:
    another site's page cannot drive a reviewer's session."""
    import asyncio
    import concurrent.futures

    from tornado.httpclient import HTTPClientError, HTTPRequest
    from tornado.websocket import websocket_connect

    url, _ = server
    ws = url.replace("http", "ws") + "/ws"

    async def connect(origin):
        try:
            conn = await websocket_connect(HTTPRequest(ws, headers={"Origin": origin}))
        except HTTPClientError as exc:
            return exc.code
        conn.close()
        return 101

    def status(origin):  # on a loop of its own (another may run in this thread)
        with concurrent.futures.ThreadPoolExecutor(1) as pool:
            return pool.submit(asyncio.run, connect(origin)).result()

    assert status("http://evil.example") == 403
    assert status(url) != 403


def test_the_server_prints_no_warnings_per_session(server):
    session = _pull(server[0])
    session.close()
    text = server[1].read_text()
    assert "Warning" not in text and "deprecat" not in text.lower(), text[-2000:]


def test_origins_default_to_the_address_served():
    from app.server import origins, parse

    assert "*" not in origins("127.0.0.1", 5006, [])
    assert origins("127.0.0.1", 5006, []) == ["localhost:5006", "127.0.0.1:5006"]
    a = parse(["--allow-websocket-origin", "review.example:443",
               "--allow-websocket-origin", "proxy:8080"])
    assert a.address == "127.0.0.1"
    assert origins(a.address, a.port, a.allow_websocket_origin)[-2:] == [
        "review.example:443", "proxy:8080"]
    with pytest.raises(SystemExit):
        parse(["--allow-websocket-origin", "http://x/y"])


# how many elements match a selector (and a filter), in the document and in every nested
# shadow root (Panel renders each component into one)
COUNT = """([sel, keep]) => {
  const out = [];
  const walk = (root) => {
    out.push(...root.querySelectorAll(sel));
    for (const e of root.querySelectorAll('*')) if (e.shadowRoot) walk(e.shadowRoot);
  };
  walk(document);
  return out.filter(e => !keep || (e.getAttribute(keep) || '').startsWith('javascript')).length;
}"""


INJECTIONS = ["H=<script>window.x=1</script>",
              "models=<details open ontoggle=window.x=2>",
              "e=[click](javascript:alert(1))",
              "eps_L=<img src=x onerror=window.x=3>"]


@pytest.mark.browser
def test_injection_urls_run_nothing_and_show_the_text(server, browser):
    url, _ = server
    for query in INJECTIONS:
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(f"{url}/?{query}&bokeh-session-id=abc")
        page.wait_for_function(FINGERPRINT, timeout=60_000)
        value = urllib.parse.unquote(query.split("=", 1)[1])
        page.get_by_text(value[:20], exact=False).first.wait_for(timeout=10_000)
        assert page.evaluate("() => window.x") is None
        # no element made from a value: no <img> or <details> anywhere (Panel uses neither),
        # shadow roots included
        assert page.evaluate(COUNT, ["img, details", ""]) == 0
        assert page.evaluate(COUNT, ["a", "href"]) == 0  # no javascript: link
        assert page.evaluate(COUNT, ["div", ""]) > 50  # the walk reaches the components
        search = page.evaluate("() => window.location.search")
        assert "bokeh-session-id" not in search and "<" not in urllib.parse.unquote(search)
        page.close()


@pytest.mark.browser
def test_an_idle_page_receives_nothing_while_another_session_works(server, browser):
    """Page B is left alone while page A's slider redraws: B's websocket receives no
    message at all (no busy spinner, no plot, nothing)."""
    url, _ = server
    frames = []
    b = browser.new_page(viewport={"width": 1400, "height": 1000})
    b.on("websocket", lambda ws: ws.on("framereceived", lambda payload: frames.append(payload)))
    b.goto(url + "/")
    b.wait_for_function(FINGERPRINT, timeout=60_000)
    a = browser.new_page(viewport={"width": 1400, "height": 1000})
    a.goto(url + "/")
    a.wait_for_function(FINGERPRINT, timeout=60_000)
    a.locator(".bk-tab", has_text="Bifurcation").first.click()  # heavy work for A
    a.wait_for_timeout(3000)
    b.wait_for_timeout(1000)
    seen = len(frames)
    before = a.evaluate(FINGERPRINT)
    for _ in range(3):
        nudge_slider(a)
        a.wait_for_function(f"(b) => {{ const f = ({FINGERPRINT})(); return f && f !== b; }}",
                            arg=before, timeout=30_000)
        before = a.evaluate(FINGERPRINT)
    a.wait_for_timeout(1500)
    assert frames[seen:] == [], [json.loads(f)["msgtype"] if f.startswith("{") else f[:80]
                                 for f in frames[seen:]][:5]
    a.close()
    b.close()


def test_polling_sessions_never_stalls_the_sessions_work(monkeypatch):
    """/sessions is open to any client, and with ten sessions open a collection of
    everything holds the interpreter for 0.5-1 s: polled ten times a second (as the benches
    did) it took most of the event loop's time. It collects only while no redraw job is
    queued or running, after a session closed, at most once in IDLE_INTERVAL (on a clock the
    test sets), and reports the jobs on every request."""
    import types
    from unittest import mock

    import tornado.httputil
    import tornado.web

    from app import collect, server

    clock = [100.0]
    pool = types.SimpleNamespace(pending=0)
    calls = []
    collector = collect.Collector(busy=lambda: pool.pending > 0, clock=lambda: clock[0])
    monkeypatch.setattr(collect.gc, "collect", lambda: calls.append(clock[0]))
    monkeypatch.setattr(server, "POOL", pool)
    monkeypatch.setattr(server, "COLLECTOR", collector)

    def poll() -> dict:  # the handler on a request of its own, no server (nothing is sent)
        request = tornado.httputil.HTTPServerRequest(
            start_line=tornado.httputil.RequestStartLine("GET", "/sessions", "HTTP/1.1"),
            headers=tornado.httputil.HTTPHeaders({"Host": "127.0.0.1"}),
            connection=mock.Mock())
        handler = server.SessionsHandler(tornado.web.Application(), request)
        out = []
        handler.write = out.append
        handler.get()
        return out[0]

    # (time, jobs, a session closes before the poll): idle polls with and without closes,
    # then polls while jobs run, then idle again
    for t, jobs, closes in ((100.0, 0, True), (100.2, 0, True), (100.9, 0, False),
                            (101.0, 0, False), (101.5, 0, True), (102.0, 0, False),
                            (103.0, 2, True), (104.0, 1, False), (106.0, 3, True),
                            (106.5, 0, False), (107.0, 0, False)):
        clock[0], pool.pending = t, jobs
        if closes:
            collector.closed()
        body = poll()
        assert body["jobs"] == jobs and body["states"] >= 0
    assert calls == [100.0, 101.0, 102.0, 106.5]  # (a close waits out the interval)
