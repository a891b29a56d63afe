"""``hil sweep``: campaigns of thousands of closed-loop cases, batched, on all cores or Dask.

The rooms: :mod:`.spec` (the campaign file) and :mod:`.cases` (one case, its key, the
provisional :mod:`.mismatch` hook); the batched closed loop (:mod:`.batched_loop` over
plant.batch.BatchPlant with the batched controllers ``batched_*``, :mod:`.noise`,
:mod:`.batched_wire`, :mod:`.batched_metrics`); :mod:`.engine` (a chunk of cases, batched
or through the scalar reference); :mod:`.executors` (local cores, Dask); :mod:`.results`
(journal, CSV, Parquet), :mod:`.campaign` (the whole run, resume, dry run),
:mod:`.progress`, :mod:`.summary` and :mod:`.figures`.
"""

#: how a chunk's cases run: batched (BatchPlant + batched controllers) or scalar (the
#: reference: plant.Plant + the scalar controllers, hil sim's loop, case by case)
ENGINES = ("batched", "scalar")
