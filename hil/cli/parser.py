"""argparse as ``hil`` wants it: every refusal one line, negative numbers taken as values.

- :class:`HilParser` prints ``hil: error: ...`` in one line (no usage block) and exits 2,
  for the top-level parser and every sub-command alike (argparse makes the sub-parsers
  of the same class).
- A value such as ``-1e6`` or ``-5`` is a value, not an unknown option (argparse alone
  takes ``-1e6`` for an option): ``--excitation-scale -1e6`` reaches the option's own
  check, which names what is allowed. No option of ``hil`` looks like a number.
- :func:`foreign_flags` names the commands a flag belongs to when it is given to one it
  does not (``hil sim --faults`` -> "--faults is an option of hil loop, hil run, hil dsp").
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Mapping, Sequence
from typing import NoReturn

# a number with an optional exponent, or an infinity: a value, never an option
NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$|^-inf(?:inity)?$", re.I)


class HilParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line and whose values may be negative."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        help_ = f" ({self.prog} --help lists the options)" if " " in self.prog else ""
        print(f"hil: error: {message}{help_}", file=sys.stderr)
        sys.exit(2)


def foreign_flags(command: str | None, extras: Sequence[str],
                  commands: Mapping[str, argparse.ArgumentParser]) -> str:
    """The one line for arguments ``command`` does not take: the first of them, and which
    commands it is an option of, if any."""
    where = f"hil {command}" if command else "hil"
    first = extras[0]
    if not first.startswith("-") or NEGATIVE_NUMBER.match(first):
        return f"{where}: unexpected argument {first!r}"
    flag = first.split("=", 1)[0]
    owners = [f"hil {name}" for name, p in commands.items()
              if name != command and flag in p._option_string_actions]
    if owners:
        return (f"{where}: {flag} is an option of {', '.join(owners)}, not of {where} (it "
                "would do nothing here)")
    return f"{where}: unrecognized argument {flag}"
