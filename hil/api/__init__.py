"""The documented Python API of stabilizer-hil (docs/api.md).

- :class:`Bench`: a bus (virtual, udp, vcan0, can0 or a profile) and a DSP kind (python, c,
  external) opened once for many runs; :meth:`Bench.run` returns a :class:`Run`.
- :func:`simulate`: the offline closed loop (``hil sim``).
- :mod:`hil.api.asserts`: assertions in the domain's words (settling, μθ, safe state,
  commands on time), each naming the figure, the bound and the run directory.
- :mod:`hil.api.pytest_plugin`: ``--hil-bus``, ``--hil-dsp``, the ``hil_bench`` fixture.

The CLI (hil.cli) parses and prints; what it runs is here (hil.api.compose).
"""

from hil.api.bench import DSP_KINDS, Bench, simulate
from hil.api.run import Run

__all__ = ["DSP_KINDS", "Bench", "Run", "simulate"]
