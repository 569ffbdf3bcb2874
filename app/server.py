"""``tether-dashboard``: serve the dashboard with Panel.

Safe to share by link (issue 14): session ids are signed with a secret (generated at start,
or the operator's ``BOKEH_SECRET_KEY``), a link that names a session id opens a new session
with the same view instead of joining someone else's, and websocket connections are taken
only from the origins of the address served (``--allow-websocket-origin`` adds more).
"""

from __future__ import annotations

import argparse
import os
import secrets
import socket
import sys
import urllib.parse
from pathlib import Path

import panel as pn
import tornado.ioloop
import tornado.web
from bokeh.protocol.exceptions import ProtocolError
from panel.io.server import DocHandler, WSHandler

import tethermodel as tm
from tethermodel import engine

from .collect import COLLECTOR, TICK
from .compute import RESOLUTIONS
from .main import create_app, local_dist
from .report import Reports, errata_text
from .state import LIVE_STATES
from .work import POOL

# a session whose browser connection closed is destroyed (and its memory freed) this many
# milliseconds later, checked as often
SESSION_CLEANUP_MS = 2000
# the largest request head the server reads [bytes]: a query of 100 kB must still give the
# page (whose session token repeats the query), and no request may hold more memory
MAX_HEADER_BYTES = 1 << 20
SESSION_ID = "bokeh-session-id"


class SessionsHandler(tornado.web.RequestHandler):
    """``/sessions``: JSON with the number of dashboard states alive (one per open session:
    shows that closed sessions free their memory) and the number of redraw jobs queued or
    running (0: every session is drawn in full). The states are counted after the
    collection :data:`app.collect.COLLECTOR` runs when the server is idle after a session
    closed (:meth:`~app.collect.Collector.when_idle`); while it works they are counted as
    the last collection left them, so that no client can stall the sessions' work (with
    ten sessions open a collection of everything holds the interpreter for 0.5-1 s)."""

    def get(self) -> None:
        COLLECTOR.when_idle()
        self.write({"states": len(LIVE_STATES), "jobs": POOL.pending})


class ErrataHandler(tornado.web.RequestHandler):
    """``/errata``: the errata of the printed Note as plain text (the About pane links it)."""

    def get(self) -> None:
        self.set_header("Content-Type", "text/plain; charset=utf-8")
        self.write(errata_text())


class PageHandler(DocHandler):
    """Panel's page handler, except that a request naming a session id is redirected to
    the same URL without it: a link opens a new session with the same view, never a live
    one (with signed sessions a forged id would otherwise get HTTP 403)."""

    async def get(self, *args, **kwargs):
        if SESSION_ID in self.request.arguments:
            query = [(k, v) for k, v in urllib.parse.parse_qsl(
                self.request.query, keep_blank_values=True) if k != SESSION_ID]
            self.redirect(self.request.path + ("?" + urllib.parse.urlencode(query)
                                               if query else ""))
            return
        return await super().get(*args, **kwargs)


class SocketHandler(WSHandler):
    """Panel's websocket handler, except that a refused connection (a forged or expired
    session token, a wrong subprotocol) is closed with one log line: Bokeh raises after
    closing it, which Tornado logged as an uncaught exception with a traceback."""

    def open(self, *args, **kwargs):
        try:
            return super().open(*args, **kwargs)
        except ProtocolError as exc:
            print(f"tether-dashboard: websocket refused: {exc}", file=sys.stderr, flush=True)
            return None


def serve_stylesheets_locally() -> None:
    """Send Panel's CDN fallback for stylesheet addresses to the server's own copy.

    Panel restyles a model that no document holds (a root built outside the session, or
    one of a destroyed session) for its CDN, and does so in place on the stylesheet
    objects that the current session's models share: that session's loading.css and
    markdown.css then came from cdn.holoviz.org (a browser test saw it once in a CI run;
    reproduced in a test). This server serves every file itself (an air-gapped review room
    reaches no CDN), so the fallback is its own copy. Panel's two callers of its
    ``patch_stylesheet`` get the wrapper; a second call changes nothing."""
    from panel import reactive
    from panel.io import resources

    patch = resources.patch_stylesheet
    if getattr(patch, "local", False):
        return

    def local(stylesheet, dist_url: str) -> None:
        patch(stylesheet, local_dist() if dist_url == resources.CDN_DIST else dist_url)

    local.local = True
    resources.patch_stylesheet = reactive.patch_stylesheet = local


def warm() -> None:
    """Compile (or load from the disk cache) every kernel before serving (the rigid
    models' and the lumped tether's), and build the default mission's density table. A
    compile cannot stop at a check(): left to the first release, the lumped tether's (30 s
    on a fresh checkout) held that session's stage, and the page it came from, that long."""
    engine.warm()
    tm.lumped.warm()
    m = tm.Mission()
    tm.history(m.params(), 1, drag=m)


def _origin(text: str) -> str:
    """``HOST[:PORT]`` checked (no scheme, no path)."""
    host, _, port = text.rpartition(":") if ":" in text else (text, "", "")
    if not host or "/" in text or (port and not port.isdigit()):
        raise argparse.ArgumentTypeError(f"expected HOST[:PORT], got {text!r}")
    return text


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="tether-dashboard",
                                 description="Serve the tethered-probe dynamics dashboard.")
    ap.add_argument("--port", type=int, default=5006, help="TCP port (default 5006)")
    ap.add_argument("--address", default="127.0.0.1",
                    help="address to listen on (default 127.0.0.1; 0.0.0.0 for all "
                         "interfaces)")
    ap.add_argument("--allow-websocket-origin", action="append", type=_origin, default=[],
                    metavar="HOST[:PORT]",
                    help="a browser origin allowed to connect besides the address served "
                         "(a reverse proxy, a team host name); repeatable")
    ap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="a Dask scheduler: Fig. 1 and the parameter map are computed on its "
                         "cluster (default: in this process)")
    ap.add_argument("--report-resolution", choices=list(RESOLUTIONS), default="fine",
                    help="the resolution of the report button's figures: the dashboard's "
                         "finest stage (default; minutes of work), or medium or coarse for "
                         "a draft on a small server")
    ap.add_argument("--studies", metavar="DIR", type=Path,
                    help="a directory of stored studies (Zarr, tethermodel study --out): a "
                         "Study view browses them")
    args = ap.parse_args(argv)
    if args.studies is not None and not args.studies.is_dir():
        ap.error(f"--studies must be a directory, got {str(args.studies)[:200]!r}")
    if not 1 <= args.port <= 65535:
        ap.error(f"--port must be in [1, 65535], got {args.port}")
    return args


def origins(address: str, port: int, extra: list[str]) -> list[str]:
    """The websocket origins accepted: the address served (for 0.0.0.0 or ::, this host's
    names), localhost, and ``extra``."""
    hosts = ["localhost", "127.0.0.1"]
    if address in ("0.0.0.0", "::", ""):
        hosts += [socket.gethostname(), socket.getfqdn()]
    else:
        hosts.append(address)
    out = [f"{h}:{port}" for h in dict.fromkeys(hosts)]
    return out + [o for o in extra if o not in out]


def server_options(args: argparse.Namespace) -> dict:
    """Keyword arguments of ``pn.serve`` for the parsed options."""
    secret = os.environ.get("BOKEH_SECRET_KEY") or secrets.token_urlsafe(32)
    return dict(port=args.port, address=args.address, show=False, start=False,
                liveness=True, title="tethermodel", verbose=False,
                websocket_origin=origins(args.address, args.port,
                                         args.allow_websocket_origin),
                extra_patterns=[(r"/sessions", SessionsHandler), (r"/errata", ErrataHandler)],
                check_unused_sessions_milliseconds=SESSION_CLEANUP_MS,
                unused_session_lifetime_milliseconds=SESSION_CLEANUP_MS,
                sign_sessions=True, secret_key=secret, generate_session_ids=True,
                http_server_kwargs={"max_header_size": MAX_HEADER_BYTES})


def install_handlers(server) -> int:
    """Serve pages with :class:`PageHandler` and websockets with :class:`SocketHandler`
    (Panel's routes, their handler classes swapped); returns how many routes changed."""
    ours = {DocHandler: PageHandler, WSHandler: SocketHandler}
    n = 0
    for rule in server._tornado.wildcard_router.rules:
        if rule.target in ours:
            rule.target = ours[rule.target]
            n += 1
    return n


def main(argv: list[str] | None = None) -> None:
    """Parse options, warm the kernels and serve ``/`` (with ``/liveness`` and
    ``/sessions``) until stopped."""
    args = parse(argv)
    Reports.level = RESOLUTIONS[args.report_resolution]
    if args.studies is not None:
        from .studyview import Studies

        Studies.directory = args.studies.resolve()
    if args.scheduler:
        from dask.distributed import Client

        from .compute import Cluster

        try:
            Cluster.client = Client(args.scheduler, timeout=10)
        except OSError as exc:
            raise SystemExit(f"tether-dashboard: no Dask scheduler at {args.scheduler}: "
                             f"{exc}") from None
    warm()
    serve_stylesheets_locally()
    server = pn.serve({"/": create_app}, **server_options(args))
    if install_handlers(server) != 2:
        raise RuntimeError("tether-dashboard: Panel's page and websocket routes not found")
    COLLECTOR.install()  # (after the warm-up: what it left is frozen)
    tornado.ioloop.PeriodicCallback(COLLECTOR.tick, TICK * 1000).start()
    print(f"tether-dashboard: serving on http://{args.address}:{args.port}/", flush=True)
    server.start()
    server.io_loop.start()


if __name__ == "__main__":
    main(sys.argv[1:])
