"""The batched engine: N closed-loop runs stepped together, below hil.campaign and hil.bench.

A campaign orchestrates (hil.campaign: its spec, cases, journal, summary); this package
simulates. The rooms: :mod:`.loop` (the closed-loop tick of hil/loop/closed_loop.py over
plant.batch.BatchPlant), :mod:`.kit_law` (N contexts of a controller's C port, the DSP kit's
law in its host build, one C call per tick), :mod:`.noise` (the scalar Plant's gyro noise
per run, ``c/gauss.c``), :mod:`.wire` (the frames' rounding), :mod:`.metrics` (the scores of
hil.record.metrics on running sums), :mod:`.excitation` (each case's road), :mod:`.runner`
(a chunk of cases, batched or through the scalar reference), :mod:`.traces` (the tuner's
runs, kept per tick, N gain sets in one batch) and :mod:`.executors` (where the chunks run:
local cores or Dask). What a case must offer the engine is :class:`.case.EngineCase`.
"""

#: how a chunk's cases run: batched (BatchPlant + the kit's C laws) or scalar (the
#: reference: plant.Plant + the scalar controllers, hil sim's loop, case by case)
ENGINES = ("batched", "scalar")
