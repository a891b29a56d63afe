"""The host path: run the command directly where the host has vcan itself, and choosing it.

``STABILIZER_VM_MODE=host`` (or ``run --host``) picks this path: same environment and
cwd handling as in the guest (guest.py), same CompletedRun, no QEMU.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from .common import DEFAULT_TIMEOUT_S, PROG, CompletedRun, VMError, VMTimeout
from .guest import command_cwd, guest_env
from .prepare import vm_available
from .qemu import run_in_vm
from .streaming import Sink, follow


def host_can_available(vcans: Sequence[str] = ("vcan0",)) -> tuple[bool, str]:
    """Can the command run on this host directly (AF_CAN works, the vcans are up)?"""
    import socket

    if not hasattr(socket, "AF_CAN"):
        return False, "this Python has no socket.AF_CAN (not Linux?): use the VM"
    for v in vcans:
        try:
            with socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW) as s:
                s.bind((v,))
        except OSError as e:
            if e.errno == 97:  # EAFNOSUPPORT
                return False, f"no CAN in this kernel (AF_CAN: errno 97): use the VM ({PROG})"
            return False, (
                f"{v} not usable ({e.strerror}): modprobe vcan; "
                f"ip link add dev {v} type vcan; ip link set up {v}"
            )
        try:
            flags = int(Path(f"/sys/class/net/{v}/flags").read_text(), 16)
        except OSError:
            flags = 1
        if not flags & 1:  # IFF_UP
            return False, f"{v} is down: ip link set up {v}"
    return True, f"host SocketCAN ready: {', '.join(vcans)} up on kernel {os.uname().release}"


def run_on_host(
    cmd: Sequence[str],
    cwd: str | os.PathLike | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    env: Mapping[str, str] | None = None,
    *,
    stream_stdout: Sink | None = None,
    stream_stderr: Sink | None = None,
    **_vm_only: object,
) -> CompletedRun:
    """run_in_vm's twin for a host that has vcan itself: same env/cwd/result, no VM.

    VM-only arguments (shares, vcans, console, memory, cpus) are accepted and ignored.
    """
    cwd = command_cwd(cmd, cwd)
    full_env = dict(os.environ)
    guest = guest_env(env)
    guest.pop("HOME", None)
    guest.pop("STABILIZER_IN_VM", None)
    full_env.update(guest)
    if env and "HOME" in env:
        full_env["HOME"] = env["HOME"]
    with tempfile.TemporaryDirectory(prefix="stabilizer-host-run-") as tmp:
        out_p, err_p = Path(tmp) / "stdout", Path(tmp) / "stderr"
        t0 = time.monotonic()
        with open(out_p, "wb") as out_f, open(err_p, "wb") as err_f:
            proc = subprocess.Popen(
                list(cmd), cwd=cwd, env=full_env, stdin=subprocess.DEVNULL,
                stdout=out_f, stderr=err_f, start_new_session=True,
            )  # fmt: skip
        timed_out, stdout, stderr = follow(
            proc, out_p, err_p, stream_stdout, stream_stderr,
            t0 + timeout_s, lambda: os.killpg(proc.pid, 9),
        )  # fmt: skip
        if timed_out:
            raise VMTimeout(
                f"timeout: the command did not finish within {timeout_s:g} s (host mode); killed",
                "", stdout, stderr,
            )  # fmt: skip
        rc = proc.returncode if proc.returncode >= 0 else 128 - proc.returncode
        return CompletedRun(rc, stdout, stderr, "", 0.0, time.monotonic() - t0)


def can_mode() -> str:
    """'vm' (default) or 'host', from $STABILIZER_VM_MODE."""
    mode = os.environ.get("STABILIZER_VM_MODE", "vm") or "vm"
    if mode not in ("vm", "host"):
        raise VMError(f"STABILIZER_VM_MODE={mode!r}: use vm or host")
    return mode


def can_available() -> tuple[bool, str]:
    """vm_available(), or host_can_available() with STABILIZER_VM_MODE=host."""
    return host_can_available() if can_mode() == "host" else vm_available()


def run_can(cmd: Sequence[str], *args, **kwargs) -> CompletedRun:
    """run_in_vm(), or run_on_host() with STABILIZER_VM_MODE=host. Same arguments."""
    fn = run_on_host if can_mode() == "host" else run_in_vm
    return fn(cmd, *args, **kwargs)
