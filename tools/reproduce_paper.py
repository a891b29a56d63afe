"""Reproduce the paper's experiments on both presets: the same as ``hil reproduce``.

    python tools/reproduce_paper.py                 # docs/REPRODUCTION.md + docs/figures/
    python tools/reproduce_paper.py --out /tmp/r.md --no-figures

The work is in hil/campaign/reproduce.py, the options in hil/cli/reproduce.py (so the
installed ``hil`` command has it too).
"""

from __future__ import annotations

import sys

from hil.cli.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
