"""Running one command in the guest: the results share, the QEMU command line, the boot.

The host side of a run: a results directory (shared into the guest over 9p) gets the
command's script and vm.conf for the guest's /init; QEMU boots the cached kernel and
initramfs with the host root and the shares; the serial console is read on a thread
(READY_MARK times the boot) while the command's stdout/stderr are streamed from the
results share; the exit code comes back in the share's ``rc`` file.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from .common import DEFAULT_TIMEOUT_S, CompletedRun, VMError, VMTimeout
from .guest import command_cwd, command_script, guest_env, init_safe, tmp_binds, under
from .initramfs import READY_MARK
from .prepare import Prepared, prepare, qemu_binary, vm_available
from .streaming import Sink, follow

#: SeaBIOS's terminal escapes on the serial console, dropped from the log
_ANSI = re.compile(r"\x1b(\[[0-9;?]*[A-Za-z]|[c78])")


def _check_vcans(vcans: Sequence[str]) -> None:
    for v in vcans:
        if not v or not all(c.isalnum() or c in "_-." for c in v) or len(v) > 15:
            raise ValueError(f"bad interface name {v!r}")


def _share_paths(cwd: str, shares: Iterable[str | os.PathLike], tmp_root: str) -> list[str]:
    """The read-write shares: `shares`, plus the cwd when the guest's tmpfs would hide it."""
    share_paths = [os.path.abspath(os.fspath(s)) for s in shares]
    real_cwd = os.path.realpath(cwd)
    if under(real_cwd, tmp_root) and not any(under(real_cwd, s) for s in share_paths):
        share_paths.append(real_cwd)
    for s in share_paths:
        if not os.path.isdir(s):
            raise VMError(f"share {s} is not a directory")
        if not init_safe(s):
            raise VMError(f"share path {s!r} has characters the guest init cannot handle")
    return sorted(dict.fromkeys(share_paths), key=len)


def _vm_conf(
    results_path: str, share_paths: Sequence[str], binds: Sequence[str], vcans: Sequence[str]
) -> str:
    """vm.conf, sourced by the guest's /init (see INIT_SCRIPT for the names)."""
    conf = [
        f"RESULTS={shlex.quote(results_path)}",
        "SHARES=" + shlex.quote(" ".join(f"share{i}={p}" for i, p in enumerate(share_paths))),
        "TMPBINDS=" + shlex.quote(" ".join(binds)),
        "VCANS=" + shlex.quote(" ".join(vcans)),
        # the host root is not written during the run: let the guest cache it
        "ROOT_OPTS=,cache=loose",
    ]
    return "\n".join(conf) + "\n"


def _qemu_argv(
    qemu: str,
    prep: Prepared,
    results_path: str,
    share_paths: Sequence[str],
    memory_mib: int | None,
    cpus: int | None,
) -> list[str]:
    rw_model = "passthrough" if os.geteuid() == 0 else "none"
    mem = memory_mib or int(os.environ.get("STABILIZER_VM_MEM", "1536"))
    ncpu = cpus or int(os.environ.get("STABILIZER_VM_CPUS", "1"))
    accel = os.environ.get("STABILIZER_VM_ACCEL", "tcg")
    cpu_model = os.environ.get("STABILIZER_VM_CPU_MODEL", "max")
    if accel == "tcg" and ncpu > 1:
        accel = "tcg,thread=multi"
    argv = [
        qemu, "-accel", accel, "-cpu", cpu_model, "-m", str(mem), "-smp", str(ncpu),
        "-nographic", "-nodefaults", "-no-user-config", "-no-reboot",
        "-serial", "stdio",
        "-kernel", str(prep.vmlinuz), "-initrd", str(prep.initramfs),
        "-append", "console=ttyS0 panic=-1 loglevel=4 edd=off mitigations=off rdinit=/init",
        "-device", "virtio-rng-pci",
        "-virtfs",
        "local,path=/,mount_tag=hostroot,security_model=passthrough,readonly=on,multidevs=remap",
        "-virtfs", f"local,path={results_path},mount_tag=results,security_model={rw_model}",
    ]  # fmt: skip
    for i, p in enumerate(share_paths):
        argv += ["-virtfs", f"local,path={p},mount_tag=share{i},security_model={rw_model}"]
    return argv


def _boot(
    argv: list[str],
    results: Path,
    timeout_s: float,
    stream_stdout: Sink | None,
    stream_stderr: Sink | None,
    stream_console: Sink | None,
) -> CompletedRun:
    """Run QEMU to the end (or the timeout) and read the outcome from the results share."""
    console_chunks: list[str] = []
    ready_at: list[float] = []
    t0 = time.monotonic()
    proc = subprocess.Popen(
        argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT
    )

    def read_console() -> None:
        assert proc.stdout
        for raw in iter(proc.stdout.readline, b""):
            line = _ANSI.sub("", raw.decode(errors="replace").replace("\r", ""))
            console_chunks.append(line)
            if not ready_at and READY_MARK in line:
                ready_at.append(time.monotonic())
            if stream_console:
                stream_console(line)

    reader = threading.Thread(target=read_console, daemon=True)
    reader.start()
    timed_out, stdout, stderr = follow(
        proc, results / "stdout", results / "stderr", stream_stdout, stream_stderr,
        t0 + timeout_s, proc.kill,
    )  # fmt: skip
    reader.join(timeout=5)
    total = time.monotonic() - t0
    console = "".join(console_chunks)
    boot_s = ready_at[0] - t0 if ready_at else None
    if timed_out:
        booted = f"booted in {boot_s:.1f} s" if boot_s else "the guest never got ready"
        raise VMTimeout(
            f"timeout: the command did not finish within {timeout_s:g} s ({booted}); "
            "QEMU killed",
            console, stdout, stderr,
        )  # fmt: skip
    rc_file = results / "rc"
    if not rc_file.is_file():
        fatal = [ln for ln in console.splitlines() if "FATAL" in ln or "Kernel panic" in ln]
        why = fatal[-1].strip() if fatal else f"QEMU exited with {proc.returncode}"
        raise VMError(
            f"the guest reported no exit code ({why}); console tail:\n"
            + "\n".join(console.splitlines()[-25:]),
            console, stdout, stderr,
        )  # fmt: skip
    rc = int(rc_file.read_text().strip())
    return CompletedRun(rc, stdout, stderr, console, boot_s, total)


def run_in_vm(
    cmd: Sequence[str],
    cwd: str | os.PathLike | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    env: Mapping[str, str] | None = None,
    *,
    shares: Iterable[str | os.PathLike] = (),
    vcans: Sequence[str] = ("vcan0",),
    stream_stdout: Sink | None = None,
    stream_stderr: Sink | None = None,
    stream_console: Sink | None = None,
    memory_mib: int | None = None,
    cpus: int | None = None,
) -> CompletedRun:
    """Boot the VM, run `cmd` in the host's filesystem view at `cwd` with vcan0 up.

    Returns CompletedRun with the command's exit code and output.  Raises VMTimeout
    if it takes longer than `timeout_s` (QEMU is killed; partial output attached)
    and VMError if the VM cannot be set up or the guest dies without an exit code.
    `env` is added to the default guest environment (see the package docstring);
    `shares` are host directories mounted read-write at the same path.
    The stream_* callbacks get output as it arrives (for live progress).
    """
    cwd = command_cwd(cmd, cwd)
    if not os.path.isdir(cwd):
        raise VMError(f"cwd {cwd} is not a directory")
    ok, why = vm_available()
    if not ok:
        raise VMError(why)
    prep = prepare(quiet=True)
    qemu = qemu_binary()
    assert qemu
    _check_vcans(vcans)

    tmp_root = os.path.realpath("/tmp")
    share_paths = _share_paths(cwd, shares, tmp_root)
    genv = guest_env(env)
    binds = tmp_binds(cmd, genv, share_paths, tmp_root)

    results = Path(tempfile.mkdtemp(prefix="stabilizer-vm-"))
    results_path = os.path.realpath(results)
    try:
        os.chmod(results, 0o755)
        genv["STABILIZER_VM_RESULTS"] = results_path
        (results / "cmd.sh").write_text(command_script(list(cmd), cwd, genv))
        (results / "vm.conf").write_text(_vm_conf(results_path, share_paths, binds, vcans))
        argv = _qemu_argv(qemu, prep, results_path, share_paths, memory_mib, cpus)
        return _boot(argv, results, timeout_s, stream_stdout, stream_stderr, stream_console)
    finally:
        shutil.rmtree(results, ignore_errors=True)
