"""``hil scope RUNDIR``: a run in the browser, live while it is written and after it ended.

Its own process (a Bokeh server) reading the run directory only (hil.scope.source), so the
loop pays nothing for it. hil.scope.state holds the last rows and the whole run's
envelope, hil.scope.page draws one browser tab, hil.scope.server serves the pages and the
``/data`` endpoint, hil.scope.launch starts a scope beside a run. Needs the ``scope``
extra (bokeh); nothing here is imported without it except hil.scope.launch.
"""
