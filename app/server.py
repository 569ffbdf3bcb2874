"""``tether-dashboard``: serve the dashboard with Panel."""

from __future__ import annotations

import argparse
import gc
import sys

import panel as pn
import tornado.web

import tethermodel as tm
from tethermodel import engine

from .main import create_app
from .state import LIVE_STATES

# a session whose browser connection closed is destroyed (and its memory freed) this many
# milliseconds later, checked as often
SESSION_CLEANUP_MS = 2000


class SessionsHandler(tornado.web.RequestHandler):
    """``/sessions``: JSON with the number of dashboard states alive after a garbage
    collection (one per open session): shows that closed sessions free their memory."""

    def get(self) -> None:
        gc.collect()
        self.write({"states": len(LIVE_STATES)})


def warm() -> None:
    """Compile (or load from the disk cache) the engine's kernels before serving, and build
    the default mission's density table."""
    engine.warm()
    m = tm.Mission()
    tm.history(m.params(), 1, drag=m)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="tether-dashboard",
                                 description="Serve the tethered-probe dynamics dashboard.")
    ap.add_argument("--port", type=int, default=5006, help="TCP port (default 5006)")
    ap.add_argument("--address", default="0.0.0.0",
                    help="address to listen on (default 0.0.0.0, all interfaces)")
    args = ap.parse_args(argv)
    if not 0 <= args.port <= 65535:
        ap.error(f"--port must be in [0, 65535], got {args.port}")
    return args


def main(argv: list[str] | None = None) -> None:
    """Parse options, warm the kernels and serve ``/`` (with ``/liveness`` and
    ``/sessions``) until stopped."""
    args = parse(argv)
    warm()
    print(f"tether-dashboard: serving on http://{args.address}:{args.port}/", flush=True)
    pn.serve({"/": create_app}, port=args.port, address=args.address, show=False,
             liveness=True, websocket_origin="*", title="tethermodel", verbose=False,
             extra_patterns=[(r"/sessions", SessionsHandler)],
             check_unused_sessions_milliseconds=SESSION_CLEANUP_MS,
             unused_session_lifetime_milliseconds=SESSION_CLEANUP_MS)


if __name__ == "__main__":
    main(sys.argv[1:])
