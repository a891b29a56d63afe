"""Make the repository root importable when the package is not pip-installed.

``pytest tests/controllers`` prepends only this directory to ``sys.path`` (no ``pythonpath``
in pyproject, which this suite may not edit); an editable install makes this a no-op.
"""

import sys
from pathlib import Path

_ROOT = str(Path(__file__).resolve().parents[2])
if _ROOT not in sys.path:
    sys.path.insert(0, _ROOT)
