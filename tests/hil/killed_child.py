"""``python killed_child.py MARKER hil-args...``: runs ``hil`` in this process, as the
command line does, with a progress marker for the tests of killed runs.

After every signals row the offline loop or the plant side makes, its tick goes to MARKER
(8 bytes at offset 0, one pwrite: in the OS's hands at once, so it outlives the SIGKILL the
test sends). The test then knows the last row the process had computed, and holds the
recovered file to it. Nothing else of the run is touched.
"""

from __future__ import annotations

import os
import struct
import sys

from hil.cli.main import main
from hil.loop.closed_loop import ClosedLoop
from hil.loop.plant_side import PlantSide


def _marked(marker: int) -> None:
    tick, advance = ClosedLoop.tick, PlantSide.advance

    def marked_tick(self, k):  # type: ignore[no-untyped-def]
        row = tick(self, k)
        os.pwrite(marker, struct.pack("<q", k), 0)
        return row

    def marked_advance(self, tick_late_us):  # type: ignore[no-untyped-def]
        advance(self, tick_late_us)
        os.pwrite(marker, struct.pack("<q", self.k - 1), 0)

    ClosedLoop.tick = marked_tick  # type: ignore[method-assign]
    PlantSide.advance = marked_advance  # type: ignore[method-assign]


if __name__ == "__main__":
    fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT, 0o644)
    os.pwrite(fd, struct.pack("<q", -1), 0)
    _marked(fd)
    sys.exit(main(sys.argv[2:]))
