"""The pieces of ``hil bench`` (hil/bench/suite.py), one idea per module.

- :mod:`machine`: where and when the figures were taken (uname, CPU, versions, git, load).
- :mod:`offline`: the offline closed loop, ticks/s, and the same trajectory by solve_ivp.
- :mod:`batch`: many plants as one vectorised state array, behind an executor seam.
- :mod:`codec`: µs per encode/decode, ours vs cantools (tools/bench_codec.py runs it alone).
- :mod:`realtime`: realtime and lock-step runs through ``hil.run.bridge.run_loop``.
- :mod:`busload`: CAN bit times with worst-case stuffing, load from a run's traffic.log.
- :mod:`reliability`: fault matrix, fuzzed frames, soak.
- :mod:`badconfig`: broken configuration files through the command line.
- :mod:`markdown`: bench.json -> the markdown table (and BENCHMARKS.md).

Every function returns plain dicts (JSON-ready); each figure carries what it measured,
on what and for how long. Nothing here asserts on timing: the tests check structure.
"""
