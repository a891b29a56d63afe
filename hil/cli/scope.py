"""``hil scope RUNDIR``: the run in the browser (hil.scope), live or finished."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import threading
from pathlib import Path
from typing import Any

from hil.errors import ConfigError
from hil.record.signals_file import require_module


def cmd_scope(args: argparse.Namespace) -> int:
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port must be in 0..65535, got {args.port}")
    if not (math.isfinite(args.window_s) and args.window_s > 0):
        raise ConfigError(f"--window-s must be > 0, got {args.window_s:g}")
    require_module("bokeh", "scope", "hil scope")
    from hil.scope.launch import URL_PREFIX
    from hil.scope.server import make_server, remote_hint, url_of

    try:
        server = make_server(run_dir, args.host, args.port, args.window_s)
    except OSError as exc:
        raise ConfigError(f"cannot listen on {args.host}:{args.port}: "
                          f"{exc.strerror or exc}") from None
    url = url_of(server, args.host)
    if args.tied:
        _end_with_stdin(server)
    try:  # from here on Ctrl-C is a clean stop (exit 0), however early it comes
        server.start()
        print(f"{URL_PREFIX}{url} (rows: {url}data?last=N){remote_hint(server, args.host)}; "
              "Ctrl-C stops", flush=True)
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


def _end_with_stdin(server: Any) -> None:
    """``--tied``: stop the server when stdin ends (the run that started it closed its
    end, or is gone however it died)."""
    io_loop = server.io_loop

    def watch() -> None:
        with contextlib.suppress(OSError, ValueError):
            while sys.stdin.buffer.read(4096):
                pass
        io_loop.add_callback(io_loop.stop)

    threading.Thread(target=watch, name="scope-tie", daemon=True).start()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scope", help="a run in the browser, live while it is written",
                       description="Serve a page that plots a run directory (angles, errors "
                                   "with the residual zoomed, torques with the limits, events, "
                                   "hull motion, lateness against the deadline), following it "
                                   "while hil loop / run / sim writes it. Its own process, "
                                   "reading the files only. Needs the scope extra (bokeh).")
    p.add_argument("run_dir", metavar="RUNDIR", help="the run directory (may be still running)")
    p.add_argument("--port", type=int, default=5006, help="TCP port (default 5006; 0: any)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1; 0.0.0.0 serves other "
                        "machines)")
    p.add_argument("--window-s", type=float, default=10.0,
                   help="seconds shown scrolling (default 10)")
    # hil loop --scope / hil run --scope start it so (hil.scope.launch): end with stdin
    p.add_argument("--tied", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_scope)
