# The held-out evaluation of the DSP-model issue (issue 11): a `hil sweep` campaign.
#
# `hil sweep configs/sweeps/heldout.yaml` runs it as any campaign; `hil reproduce` runs the
# same file through the same engine (hil/campaign/heldout.py) for the robustness section
# of docs/REPRODUCTION.md, plus each mismatch's step test (scenario step, seed 0).
# Every case has the case's mismatch on the plant (hil/config/mismatch.py; "nominal" =
# none) and the preset's own DSP model in the controllers.
#
# Held out: tools/tune.py tunes on other roads and seeds (its CostSettings.road_cases:
# D 20 km/h seed 100, E 30 km/h seed 101); tests/hil/test_tuning.py checks the sets are
# disjoint. A seed draws both the road profile and the gyro noise.
#
# 4 controllers x 2 classes x 2 speeds x 5 seeds x 8 mismatches = 640 runs of 10 s
# (6.4e6 plant-steps).
sweep: heldout
description: >
  The bench preset's four controllers on ISO 8608 roads D and E at 20 and 30 km/h, five
  held-out seeds, on the nominal plant and under seven inertia / friction / unbalance /
  gyro-bias mismatches of the plant against the DSP's model.
chunk_size: 500
fixed:
  preset: bench
  scenario: road
  duration_s: 10
grid:
  controller: [smc_rbf, smc, pid, smc_rbf_paper]
  road_class: [D, E]
  speed_kmh: [20, 30]
  seed: {range: [0, 5]}
  mismatch:
    - nominal
    - inertia=1.3
    - inertia=0.7
    - friction=2
    - friction=0.5
    - unbalance=3
    - inertia=1.3,friction=2,unbalance=3
    - gyro_bias=2          # the drift calibration missed the whole bias once more
