"""The ``hil scope`` server: a Bokeh server app at ``/`` and a JSON data endpoint at ``/data``.

One :class:`ScopeState` per server reads the run directory every :data:`POLL_MS` (once for
every page open); each page streams from it. ``/data?last=N`` returns the last N rows of
the ColumnDataSource of the newest page (``&session=ID`` for another), read from the
server's copy of that page's document, which Bokeh keeps equal to the browser's: it is what
the page has, for the tests and for scripts.
"""

from __future__ import annotations

import json
import logging
import math
import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.server.server import Server
from tornado.ioloop import PeriodicCallback
from tornado.web import RequestHandler

from hil.scope.page import Page
from hil.scope.state import ScopeState

POLL_MS = 250


def _clean(values: list[Any]) -> list[Any]:
    """JSON has no NaN: None in its place (every other double round-trips exactly)."""
    return [None if isinstance(v, float) and not math.isfinite(v) else v for v in values]


class DataHandler(RequestHandler):
    """GET /data?last=N[&session=ID]: the rows the page has, as JSON columns."""

    def initialize(self, state: ScopeState, pages: dict[str, Page]) -> None:
        self.state = state
        self.pages = pages

    def get(self) -> None:
        try:
            last = int(self.get_argument("last", "1000"))
            if last < 0:
                raise ValueError
        except ValueError:
            self._reply(400, {"error": "last must be a whole number >= 0"})
            return
        wanted = self.get_argument("session", None)
        if wanted is not None and wanted not in self.pages:
            self._reply(404, {"error": f"no page with session {wanted!r}"})
            return
        sid = wanted if wanted is not None else next(reversed(self.pages), None)
        body: dict[str, Any] = {"run_dir": str(self.state.run_dir),
                                "ended": self.state.source.ended,
                                "rows_read": self.state.rows_total,
                                "session": sid}
        if sid is None:
            body.update(mode=None, rows=0, columns=[], data={})
            self._reply(200, body)
            return
        page = self.pages[sid]
        data = page.source.data
        n = len(data.get("t_s", []))
        start = max(0, n - last)
        names = [name for name in self.state.columns if name in data]
        body.update(mode=page.mode, rows=n - start, page_rows=n, columns=names,
                    data={name: _clean([float(v) for v in data[name][start:]])
                          for name in names})
        self._reply(200, body)

    def _reply(self, status: int, body: dict[str, Any]) -> None:
        self.set_status(status)
        self.set_header("Content-Type", "application/json")
        self.set_header("Cache-Control", "no-store")
        self.finish(json.dumps(body))


def make_server(run_dir: Path, host: str, port: int, window_s: float,
                state_factory: Callable[[Path, float], ScopeState] = ScopeState) -> Server:
    """The server (not yet started); ``host`` 0.0.0.0 or another address serves other
    machines (Bokeh refuses a browser whose page came from a host it was not told of, so
    any origin is allowed when the address is not a loopback one)."""
    state = state_factory(Path(run_dir), window_s)
    state.poll()
    pages: dict[str, Page] = {}
    # a closed tab's page is fed until its session is dropped (check_unused_sessions below,
    # within seconds); each push meanwhile logged "Failed sending message as connection was
    # closed" onto the console of the run beside it (hil loop --scope): benign, not shown
    logging.getLogger("bokeh.server.views.ws").setLevel(logging.ERROR)

    def new_page(doc: Any) -> None:
        page = Page(doc, state)
        sid = doc.session_context.id if doc.session_context is not None else str(id(doc))
        pages[sid] = page

        def gone(_ctx: Any) -> None:
            pages.pop(sid, None)

        doc.on_session_destroyed(gone)

    loopback = host in ("127.0.0.1", "localhost", "::1")
    port = port or free_port(host)  # Bokeh's origin check wants the port it will have
    origins = [f"localhost:{port}", f"127.0.0.1:{port}"] if loopback else ["*"]
    server = Server({"/": Application(FunctionHandler(new_page))}, address=host, port=port,
                    allow_websocket_origin=origins, num_procs=1,
                    # a closed tab's page stops being fed within seconds (Bokeh's default
                    # keeps streaming to it, and warning, for ~30 s)
                    check_unused_sessions_milliseconds=2000,
                    unused_session_lifetime_milliseconds=5000,
                    extra_patterns=[("/data", DataHandler, {"state": state, "pages": pages})])
    PeriodicCallback(state.poll, POLL_MS).start()
    return server


def free_port(host: str) -> int:
    """A port free on ``host`` now (the server binds it right after)."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def url_of(server: Server, host: str) -> str:
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
    return f"http://{shown}:{server.port}/"


def remote_hint(server: Server, host: str) -> str:
    """Where another machine finds the page, when it is served to them."""
    if host in ("127.0.0.1", "localhost", "::1"):
        return ""
    name = socket.gethostname() if host in ("0.0.0.0", "", "::") else host
    return f"; from other machines: http://{name}:{server.port}/"
