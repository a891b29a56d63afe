"""``hil sweep``: campaigns of thousands of closed-loop cases, batched, on all cores or Dask.

A campaign orchestrates; it does not simulate (the cases run in hil.engine: the batched
closed loop, the scalar reference, the executors). The rooms: :mod:`.spec` (the campaign
file) and :mod:`.cases` (one case, its key, the provisional mismatch hook); :mod:`.results`
(journal, CSV, Parquet), :mod:`.campaign` (the whole run, resume, dry run),
:mod:`.progress`, :mod:`.summary` and :mod:`.figures`.
"""
