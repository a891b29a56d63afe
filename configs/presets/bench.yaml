preset: bench
description: >
  A physically consistent platform (plant.params.BENCH: reducer and ball-screw drives with
  motor torque limits, spring equilibrator with 5 % residual unbalance, Stribeck friction,
  1.5 ms current-loop lag, 20-bit encoders, FOG-class gyros; every number sourced or marked
  as an estimate in plant/params.py and docs/plant.md). Gains: provisional, to be replaced
  by tools/tune.py.
plant_base: bench
plant: {}
rate_hz: 1000
controllers:
  smc_rbf:
    Lambda: [8, 8]
    gamma: [10, 10]
    nu: [0.5, 0.5]
    switching: sat
    phi: [0.05, 0.05]
    Gamma: [100, 100]
    b: 8.0
    weight_bound: sigma
    kappa: 0.01
    tau_max_nm: [49500, 40000]
  smc:
    Lambda: [8, 8]
    gamma: [10, 10]
    nu: [0.5, 0.5]
    switching: sat
    phi: [0.05, 0.05]
    tau_max_nm: [49500, 40000]
  pid:
    Kp: [200000, 150000]
    Ki: [50000, 40000]
    Kd: [60000, 40000]
    tau_max_nm: [49500, 40000]
bridge:
  watchdog_ms: 5
  max_bad_frames_in_row: 10
  lockstep_timeout_ms: 2000
  status_period_ms: 50
  max_delta_counter: 3
