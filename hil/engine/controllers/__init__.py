"""The controllers' batched side: each built-in law of hil/controllers for N runs at once.

:mod:`.registry` maps a controller name to its batched class; :mod:`.base` is what they
share (the estimator on arrays, the clipping and counting of Controller.update),
:mod:`.model` the DSP's nominal M(q) on arrays, :mod:`.native` the C law of the
sliding-mode ones (``hil/engine/c/batch_smc.c``).
"""
