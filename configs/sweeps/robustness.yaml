# What a controller meets before it goes onto the bench DSP: road classes and speeds, many
# road seeds, a plant that differs from the controllers' nominal model (inertia,
# friction, residual unbalance, current-loop lag, gyro bias) and noisier gyros.
# 3 controllers x 4 road cases x 300 draws = 3600 cases of 10 s (3.6e7 plant-steps).
# Each controller meets the same 300 plants and roads (grid x sample: a paired design).
sweep: robustness
description: >
  Stabilisation (Eq. 17) of the bench preset's three controllers on ISO 8608 roads D and E
  at 20 and 30 km/h, each on the same 300 random plants: inertia x U[0.8, 1.2], friction
  x U[0.5, 2] (log-uniform), residual unbalance x U[0, 3], lag x U[0.7, 1.5], gyro bias
  + N(0, 2.4e-5) rad/s, gyro noise x {1, 2, 4}; road seed and noise seed random.
chunk_size: 500
fixed:
  preset: bench
  scenario: road
  duration_s: 10
grid:
  controller: [smc_rbf, smc, pid]
  road_class: [D, E]
  speed_kmh: [20, 30]
sample:
  n: 300
  seed: 12
  factors:
    seed: {integers: [0, 1000000]}
    mismatch.inertia: {uniform: [0.8, 1.2]}
    mismatch.friction: {loguniform: [0.5, 2.0]}
    mismatch.unbalance: {uniform: [0.0, 3.0]}
    mismatch.lag: {uniform: [0.7, 1.5]}
    mismatch.gyro_bias: {normal: [0.0, 2.4e-5]}
    gyro_noise_scale: {choice: [1, 2, 4]}
