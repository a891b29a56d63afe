"""The live status of a run on the console (issue 25 item 1).

- :mod:`hil.live.snapshot`: what a run shows mid-run, taken from the plant side, the DSP
  side or the offline loop as a small dict of numbers (cheap: counters, no percentiles);
- :mod:`hil.live.text`: the same in words, for both displays;
- :mod:`hil.live.status`: where it goes: on a terminal a rich display redrawn in place by
  a viewer process (:mod:`hil.live.view`), fed through a non-blocking pipe so the loop
  never renders nor waits; elsewhere a plain line per 10 %; with ``--quiet`` nothing.
"""
