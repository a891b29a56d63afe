"""The checks of typed configuration values (``<dotted key> must be <what>, got <value>``),
for values without a declaration. They are paramspec's (paramspec/check.py), the one
dialect of the project's parameters; this module names them for hil.controllers and the
controllers brought from outside (docs/controllers.md).
"""

from __future__ import annotations

from paramspec.check import Pair, choice, flag, integer, number, pair

__all__ = ["Pair", "choice", "flag", "integer", "number", "pair"]
