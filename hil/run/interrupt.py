"""SIGINT and SIGTERM end a run at the end of a tick, never in the middle of one."""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any


@contextlib.contextmanager
def stop_on_signals(request_stop: Callable[[str], None]) -> Iterator[None]:
    """SIGINT and SIGTERM ask the loop to stop at the end of the tick (main thread only)."""
    if sys.platform == "win32" or not _is_main_thread():
        yield
        return
    previous = {}

    def handler(signum: int, _frame: Any) -> None:
        request_stop(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _is_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()
