"""Errors the command line turns into one clear line and an exit code.

Each carries a message that names what went wrong, where (file and key, or bus), and
what to try; the CLI prints it without a traceback.
"""

from __future__ import annotations


class HilError(Exception):
    """Base of every error the `hil` command reports as one line."""

    exit_code = 1


class ConfigError(HilError):
    """A preset, scenario, bus profile or excitation file is wrong (exit code 2)."""

    exit_code = 2


class BusError(HilError):
    """A CAN bus could not be opened or failed while running (exit code 3)."""

    exit_code = 3


class PlantFault(HilError):
    """The plant failed while running (an FMU plant's doStep error or NaN output,
    hil.fmi.plant_fmu): at plant time ``t_s``; ``row`` is the signals row of the tick
    whose step failed (made before the step), for the recording to keep."""

    exit_code = 1

    def __init__(self, t_s: float, detail: str) -> None:
        super().__init__(detail)
        self.t_s = t_s
        self.row: tuple[float, ...] | None = None
