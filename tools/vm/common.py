"""What every part of the VM tool shares: results, errors, exit codes, the stderr log."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

#: how the tool names itself in messages and in ``--help``
PROG = "tools/vm"
DEFAULT_TIMEOUT_S = 300.0
EXIT_TIMEOUT = 124
EXIT_VM_ERROR = 125


class VMError(RuntimeError):
    """The VM could not be set up or the guest died before reporting an exit code."""

    def __init__(self, message: str, console: str = "", stdout: str = "", stderr: str = ""):
        super().__init__(message)
        self.console = console
        self.stdout = stdout
        self.stderr = stderr


class VMTimeout(VMError):
    """The command did not finish within the timeout; QEMU was killed."""


@dataclasses.dataclass
class CompletedRun:
    returncode: int
    stdout: str
    stderr: str
    console: str  # kernel + init messages from the serial console
    boot_s: float | None  # host seconds from QEMU start to the command starting
    total_s: float  # host seconds from QEMU start to QEMU exit

    def check(self) -> CompletedRun:
        if self.returncode != 0:
            raise subprocess.CalledProcessError(
                self.returncode, "vm command", self.stdout, self.stderr
            )
        return self


def log(msg: str) -> None:
    """A progress or status line on stderr, prefixed with the tool's name."""
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)
