"""``hil sweep``: campaigns of thousands of closed-loop cases, batched, on all cores or Dask."""
