# A first look (~20 s on 2 cores): smc_rbf, smc and pid on the step and on road E at
# 30 km/h, five road seeds, with and without the wire's rounding.
sweep: smoke
description: >
  smc_rbf, smc and pid of the bench preset on the step (Eq. 16) and on ISO 8608 road E
  at 30 km/h (Eq. 17), five seeds each, with and without the CAN frames' rounding.
chunk_size: 500
fixed:
  preset: bench
  road_class: E
  speed_kmh: 30
  duration_s: 10
grid:
  controller: [smc_rbf, smc, pid]
  scenario: [step, road]
  quantize_wire: [false, true]
  seed: {range: [0, 5]}
