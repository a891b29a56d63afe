"""python-can's virtual bus with a cheaper copy of each frame sent.

``can.interfaces.virtual.VirtualBus.send`` gives every other bus on the channel its own
copy of the message through ``copy.deepcopy``: ~6 us per frame here (the generic deepcopy
machinery: memo dict, ``__reduce_ex__`` of the bytearray), of ~10 us for a whole
send + receive, and the loop moves three frames a tick. :class:`LeanVirtualBus` builds the
copy with ``can.Message(...)`` field by field instead (the same fields, its own
``bytearray``), and is otherwise python-can's class: same channel registry, same queues,
so it interoperates with plain ``virtual`` buses on the same channel in both directions.
``hil.bus.open.open_bus`` opens ``interface: virtual`` profiles with it.
"""

from __future__ import annotations

import queue
import time

import can
from can.interfaces.virtual import VirtualBus


class LeanVirtualBus(VirtualBus):
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._check_if_open()
        timestamp = msg.timestamp if self.preserve_timestamps else time.time()
        all_sent = True
        own = self.queue
        for bus_queue in self.channel:
            if bus_queue is own and not self.receive_own_messages:
                continue
            copy = can.Message(
                timestamp=timestamp,
                arbitration_id=msg.arbitration_id,
                is_extended_id=msg.is_extended_id,
                is_remote_frame=msg.is_remote_frame,
                is_error_frame=msg.is_error_frame,
                channel=self.channel_id,
                dlc=msg.dlc,
                data=bytearray(msg.data),
                is_fd=msg.is_fd,
                is_rx=bus_queue is not own,
                bitrate_switch=msg.bitrate_switch,
                error_state_indicator=msg.error_state_indicator,
            )
            try:
                bus_queue.put(copy, block=True, timeout=timeout)
            except queue.Full:
                all_sent = False
        if not all_sent:
            raise can.CanOperationError("Could not send message to one or more recipients")
