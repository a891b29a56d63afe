"""The ``hil`` command line: argument parsing and printing only, at the top of the stack."""

from hil.cli.main import main

__all__ = ["main"]
