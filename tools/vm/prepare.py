"""Getting the VM ready: can it run here (``vm_available``), and filling the cache (``prepare``)."""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
from pathlib import Path

from .cache import Lock, cache_root, write_atomic
from .common import VMError, log
from .initramfs import build_cpio, initramfs_inputs, static_busybox
from .kernel import fetch_kernel, kernel_cached, kernel_package, missing_fetch_tool


def qemu_binary() -> str | None:
    return shutil.which("qemu-system-x86_64")


@dataclasses.dataclass
class Prepared:
    package: str
    kver: str
    vmlinuz: Path
    initramfs: Path


def prepare(quiet: bool = False) -> Prepared:
    """Fetch + unpack the kernel and build the initramfs, unless cached. Idempotent."""
    pkg = kernel_package()
    assert pkg
    root = cache_root()
    kdir = root / pkg
    with Lock(root / ".lock"):
        if not kernel_cached(kdir):
            fetch_kernel(pkg, kdir)
        initrd = kdir / "initramfs.cpio"
        stamp = kdir / "initramfs.sha256"
        busybox = static_busybox()
        if busybox:
            entries, digest = initramfs_inputs(kdir, busybox)
            if not initrd.is_file() or not stamp.is_file() or stamp.read_text().strip() != digest:
                write_atomic(initrd, build_cpio(entries))
                write_atomic(stamp, (digest + "\n").encode())
                if not quiet:
                    log(f"initramfs built: {initrd} ({initrd.stat().st_size // 1024} KiB)")
        elif not initrd.is_file():
            raise VMError("no static busybox: apt-get install busybox-static")
        write_atomic(root / "current", (pkg + "\n").encode())
    return Prepared(pkg, (kdir / "kver").read_text().strip(), kdir / "vmlinuz", initrd)


def vm_available() -> tuple[bool, str]:
    """Can the VM run here?  (ok, one line).  Never boots and never downloads."""
    if os.uname().machine != "x86_64":
        return False, f"host is {os.uname().machine}: the VM harness supports x86_64 hosts only"
    qemu = qemu_binary()
    if not qemu:
        return False, "qemu-system-x86_64 not found: apt-get install qemu-system-x86"
    try:
        pkg = kernel_package(resolve=False)
    except VMError as e:
        return False, str(e)
    kdir = cache_root() / pkg if pkg else None
    kernel_is_cached = bool(kdir and kernel_cached(kdir))
    initrd_cached = bool(kdir and (kdir / "initramfs.cpio").is_file())
    if not initrd_cached and not static_busybox():
        return False, "no static busybox for the initramfs: apt-get install busybox-static"
    if kernel_is_cached:
        state = "cached" if initrd_cached else "cached, initramfs to build"
        return True, f"VM ready: {qemu}, kernel {pkg} ({state} in {cache_root()})"
    missing = missing_fetch_tool()
    if missing:
        return False, f"kernel not cached and {missing}"
    try:
        pkg = kernel_package(resolve=True)
    except VMError as e:
        return False, f"kernel not cached and {e}"
    r = subprocess.run(
        ["apt-cache", "show", "--no-all-versions", pkg], capture_output=True, text=True
    )
    if r.returncode != 0 or "Filename:" not in r.stdout:
        return False, f"kernel package {pkg} unknown to apt: run apt-get update"
    return True, f"VM can run: {qemu}, kernel {pkg} to download with apt-get (~70 MB, once)"
