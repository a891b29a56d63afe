# What a controller meets before it goes onto the bench DSP: road classes and speeds, many
# road seeds, a plant that differs from the controllers' nominal model (inertia,
# friction, residual unbalance, current-loop lag, gyro bias: hil/config/mismatch.py's
# factors on the plant) and noisier gyros.
# 4 controllers x 4 road cases x 300 draws = 4800 cases of 10 s (4.8e7 plant-steps).
# Each controller meets the same 300 plants and roads (grid x sample: a paired design).
sweep: robustness
description: >
  Stabilisation (Eq. 17) of the bench preset's four controllers on ISO 8608 roads D and E
  at 20 and 30 km/h, each on the same 300 random plants: inertia x U[0.8, 1.2], friction
  x U[0.5, 2] (log-uniform), residual unbalance x U[0.1, 3], lag x U[0.7, 1.5], gyro bias
  x U[0.05, 2] (what the drift calibration left), gyro noise x {1, 2, 4}; road seed and
  noise seed random. The controllers keep the DSP's nominal model.
chunk_size: 500
fixed:
  preset: bench
  scenario: road
  duration_s: 10
grid:
  controller: [smc_rbf, smc, pid, smc_rbf_paper]
  road_class: [D, E]
  speed_kmh: [20, 30]
sample:
  n: 300
  seed: 12
  factors:
    seed: {integers: [0, 1000000]}
    mismatch.inertia: {uniform: [0.8, 1.2]}
    mismatch.friction: {loguniform: [0.5, 2.0]}
    mismatch.unbalance: {uniform: [0.1, 3.0]}
    mismatch.lag: {uniform: [0.7, 1.5]}
    mismatch.gyro_bias: {uniform: [0.05, 2.0]}
    gyro_noise_scale: {choice: [1, 2, 4]}
