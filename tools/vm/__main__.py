"""``python tools/vm ...``: this directory run as a script (or ``python -m vm`` in tools/)."""

import os
import sys

if __package__:
    from .cli import main
else:
    # Run as a directory: sys.path[0] is this directory and there is no parent package.
    # Import the package from tools/ instead, so its modules import each other relatively
    # and do not shadow top-level names.
    _here = os.path.dirname(os.path.abspath(__file__))
    if sys.path and os.path.abspath(sys.path[0] or ".") == _here:
        sys.path[0] = os.path.dirname(_here)
    else:
        sys.path.insert(0, os.path.dirname(_here))
    from vm.cli import main

sys.exit(main())
