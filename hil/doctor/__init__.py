"""``hil doctor``: what on this machine and its CAN bus will cost the loop its deadlines.

Every check is a pure function of a root directory (``root/proc/...``, ``root/sys/...``;
``Path("/")`` on the machine itself, a fake tree in the tests) and, for the bus, of an
injectable runner of ``ip -details -statistics -json link show DEV``. Nothing here needs
root or changes anything. Each returns a :class:`~hil.doctor.checks.Check`: ok / warn /
fail, what was found, and what to do.

- :mod:`checks`: the verdict type and the readers of /proc and /sys files.
- :mod:`machine`: kernel preemption, isolated CPUs, governor, idle states, RT throttling,
  the RT-priority and memory-lock limits, swap.
- :mod:`can`: the CAN interface (state, bit timing, restart-ms, error counters, queue) and
  whether it matches the bus profile.
- :mod:`report`: all of them plus the empty-loop floor (hil.bench.floor), the screen and
  the JSON.

Rank: above bench (it uses the floor), below cli; only ``hil.cli.doctor`` imports it.
"""
