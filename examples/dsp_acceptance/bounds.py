"""The acceptance bounds, per preset: what the DSP under test must meet.

Measured for the ``bench`` preset with the software DSP (hil sim, Python and C alike): the
step settles (2 % band) in 0.964 s (az) and 0.651 s (el); on the road (ISO 8608 class D,
20 km/h, seed 0) μθ over the window is 0.033 mrad (az) and 0.112 mrad (el). The bounds keep
a margin over these for the wire's rounding and a real-time loop's jitter; a DSP team sets
its own from its requirements. A preset is looked up by its file's stem; a bound it does
not name skips the test that needs it, with the reason.

``bench-20hz`` is the VM's (tests/vm/test_vm_dsp_acceptance.py): under QEMU's TCG the guest
is woken up to ~150 ms late, so a few commands in a hundred arrive after their tick (at
50 Hz, 4 of 50 did); its on-time bound says so and it has no settling or road bounds.
"""

from __future__ import annotations

from typing import Any

BOUNDS: dict[str, dict[str, Any]] = {
    "bench": {
        "settling_s": {"az": 1.2, "el": 0.8},
        "road_mu_theta_rad": {"az": 0.1e-3, "el": 0.25e-3},
        "step_duration_s": 4.0,  # the step is at 2 s: the run must hold the settling
        "road_duration_s": 3.0,
        "on_time_min": 0.98,  # a loaded CI machine misses a tick now and then; ask 1.0 at
        # the bench
    },
    "bench-20hz": {"on_time_min": 0.9},
}
