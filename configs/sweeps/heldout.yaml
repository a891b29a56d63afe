# The held-out evaluation of the DSP-model issue (issue 11), as a grid of factors.
#
# Each factor lists its levels; the cases are the Cartesian product of all factors
# (hil/campaign/heldout.py: grid_cases, run_cases). Every case runs offline
# (hil.run.sim.run_offline) on `preset`, `duration_s` long, with the case's mismatch on
# the plant (hil/config/mismatch.py; "nominal" = none) and the preset's own DSP model in
# the controllers. `hil reproduce` runs this grid for the robustness section of
# docs/REPRODUCTION.md (the road cases; the step cases under mismatch are the same
# function with scenario: step).
#
# Held out: tools/tune.py tunes on other roads and seeds (its CostSettings.road_cases:
# D 20 km/h seed 100, E 30 km/h seed 101); tests/hil/test_tuning.py checks the sets are
# disjoint. A seed draws both the road profile and the gyro noise.
#
# 4 controllers x 1 scenario x 2 classes x 2 speeds x 5 seeds x 8 mismatches = 640 runs
# of 10 s (6.4e6 ticks; a few minutes on 2 cores).
sweep: heldout
preset: bench
duration_s: 10
factors:
  controller: [smc_rbf, smc, pid, smc_rbf_paper]
  scenario: [road]
  road_class: [D, E]
  speed_kmh: [20, 30]
  seed: [0, 1, 2, 3, 4]
  mismatch:
    - nominal
    - inertia=1.3
    - inertia=0.7
    - friction=2
    - friction=0.5
    - unbalance=3
    - inertia=1.3,friction=2,unbalance=3
    - gyro_bias=2          # the drift calibration missed the whole bias once more
