"""Echo suppression: a node's own frames handed back by the interface are dropped.

python-can's udp_multicast has no ``receive_own_messages=False``: every node hears itself.
"""

from __future__ import annotations

from collections import deque

import can

from hil.bus.wrapper import BusWrapper

# frames remembered as our own: 4096 is >1 s at 1 kHz (3 frames a tick), so an echo
# delivered after a long stall of either process is still known (64 was ~10 ms at 2 kHz,
# and a 29 ms stall let 168 echoes through as `wrong_sender`). A peer's frame can never be
# taken for an echo: the key holds the CAN ID, and the DSP sends on other IDs than ours.
ECHO_MEMORY = 4096


class EchoSuppressingBus(BusWrapper):
    """Drops received frames identical (ID and data) to one this node sent among its last
    ``ECHO_MEMORY``: our own frames handed back by the interface, however late.

    Every frame this node sends carries its tick or an alive counter and a CRC, so a frame
    identical to one of ours is our echo; a peer sends on other IDs.
    """

    def __init__(self, inner: can.BusABC) -> None:
        super().__init__(inner, getattr(inner, "channel_info", "echo-suppressed"))
        self._recent: dict[tuple[int, bytes], int] = {}
        self._order: deque[tuple[int, bytes]] = deque()
        self.echoes_dropped = 0

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._inner.send(msg, timeout)
        key = (msg.arbitration_id, bytes(msg.data))
        self._recent[key] = self._recent.get(key, 0) + 1
        self._order.append(key)
        if len(self._order) > ECHO_MEMORY:
            old = self._order.popleft()
            n = self._recent[old] - 1
            if n:
                self._recent[old] = n
            else:
                del self._recent[old]

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        msg = self._inner.recv(timeout)
        if msg is not None and (msg.arbitration_id, bytes(msg.data)) in self._recent:
            self.echoes_dropped += 1
            return None, False
        return msg, False
