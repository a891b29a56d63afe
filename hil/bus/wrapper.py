"""One base for the buses that wrap another bus (echo suppression, fault injection, fake time).

python-can's seam is ``BusABC.send`` and ``BusABC._recv_internal``; a wrapper writes only
the hook it changes (``_recv_internal``, and ``send`` where it alters what goes out), and
this base does the rest: it sends through to the inner bus and shuts both down. A wrapper
that drops frames or keeps its own time sets ``single_attempt``: then ``recv`` makes one
attempt per call instead of python-can's retry on the wall clock.
"""

from __future__ import annotations

import can


class BusWrapper(can.BusABC):
    """A ``can.BusABC`` over ``inner``: the loop cannot tell it is there."""

    single_attempt = False

    def __init__(self, inner: can.BusABC, channel_info: str) -> None:
        self._inner = inner
        super().__init__(channel=getattr(inner, "channel_info", channel_info))
        self.channel_info = channel_info

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._inner.send(msg, timeout)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self._inner.recv(timeout), False

    def recv(self, timeout: float | None = None) -> can.Message | None:
        """With ``single_attempt``, a frame the wrapper dropped returns None at once.

        ``BusABC.recv`` would retry until ``timeout`` on the wall clock, hiding the drop
        from a loop that waits on its own (possibly fake) clock; the loop polls again.
        """
        if not self.single_attempt:
            return super().recv(timeout)
        msg, _ = self._recv_internal(timeout)
        return msg

    def shutdown(self) -> None:
        super().shutdown()
        self._inner.shutdown()
