#!/usr/bin/env python3
"""Throwaway QEMU VM with a real Linux kernel and vcan, for the SocketCAN tests.

Many machines (containers, CI runners) have no CAN in their kernel: AF_CAN fails
with errno 97 and ``ip link add ... type vcan`` says "Unknown device type".  This
tool boots a stock Debian kernel (which has vcan) under QEMU/TCG, shares the
host's own root filesystem into the guest read-only over 9p, brings up vcan0 and
runs one command there with ``chroot``, so the command sees the same files, the
same venv and the same repo as on the host -- only the kernel is different.

Subcommands (``python tools/vm.py SUBCOMMAND --help`` for details):

  check     one line: can the VM run here, and if not what is missing and how
            to get it.  Exit 0 when it can, 1 when it cannot.  Never boots.
  prepare   fetch the kernel package (``apt-get download``), unpack it, pick the
            modules and build the initramfs into the cache.  Idempotent: a rerun
            with a warm cache does nothing.  ``run`` calls it on its own.
  run       boot, run ``CMD ...`` inside the guest with vcan0 up, stream its
            stdout/stderr, exit with CMD's exit code.

Examples::

  python tools/vm.py check
  python tools/vm.py run -- ip -details link show vcan0
  python tools/vm.py run --cwd /work/main -- python -m pytest tests/vm -k inside
  python tools/vm.py run --timeout 600 -- sh -c 'candump -L vcan0 & cansend vcan0 123#01; sleep 1'

What the guest sees
  * ``/``              the host's root, read-only (9p).  Writes outside the
                       places below fail with EROFS.
  * ``/tmp``           a fresh tmpfs, also ``/run`` and ``/dev/shm``.  Host dirs
                       under /tmp that the command needs -- $VIRTUAL_ENV, PATH and
                       PYTHONPATH entries, the command's own dir -- are bound into
                       it read-only, so a venv or checkout under /tmp still works.
  * ``--share DIR``    DIR read-write at the same path (repeatable).  The cwd is
                       shared read-write on its own when it lies under /tmp
                       (it would otherwise be hidden by the tmpfs), e.g. pytest's
                       tmp_path.  Anything the command writes there is on the
                       host afterwards.
  * network            only ``lo`` and the vcan interfaces (default vcan0, more
                       with ``--vcan NAME``), all up.  No other network.
  * environment        PATH, VIRTUAL_ENV, PYTHONPATH, LANG/LC_* and TERM taken
                       from the host, HOME=/tmp/home (writable), plus
                       STABILIZER_IN_VM=1 and anything given with ``-e K=V``.
  * user               root, in a guest that is powered off afterwards.

Speed: no KVM (nested virtualisation hangs here), so the CPU is emulated (TCG):
boot ~5-10 s, Python ~10x slower than on the host, a python-can socketcan round
trip ~2 ms.  Assert nothing about wall-clock timing inside the VM.

Cache: ``$STABILIZER_VM_CACHE`` or ``~/.cache/stabilizer-hil/vm``: per kernel
package a directory with vmlinuz, the few modules needed and initramfs.cpio
(~15 MB in all; the 70 MB .deb is deleted after unpacking).  Delete the
directory to start over.

Environment knobs:
  STABILIZER_VM_CACHE    cache directory (above)
  STABILIZER_VM_KERNEL   kernel package to use, e.g. linux-image-6.1.0-58-amd64
                         (default: what the cache has, else what the
                         linux-image-amd64 meta package points to)
  STABILIZER_VM_MEM      guest memory in MiB (default 1536)
  STABILIZER_VM_CPUS     guest vCPUs (default 1: with 2 under multi-threaded TCG a
                         busy 2-core host ran Python ~3-5x slower, measured)
  STABILIZER_VM_CPU_MODEL  QEMU -cpu (default max; qemu64 lacks what numpy needs)
  STABILIZER_VM_ACCEL    QEMU accelerator (default tcg; kvm hangs here)

Host packages (Debian/Ubuntu): qemu-system-x86 busybox-static, and for the
can-utils tests can-utils.  The kernel comes from the Debian archive through
``apt-get download`` (run ``apt-get update`` first on a fresh machine).

No VM needed where the host has vcan itself (a normal Linux box after
``modprobe vcan``): ``run --host`` / ``check --host`` or STABILIZER_VM_MODE=host
run the same command directly, with the same PATH/PYTHONPATH handling.

Exit codes of ``run``: the command's own; 124 on timeout (QEMU killed);
125 when the VM cannot be set up or the guest died before reporting a code.
"""

from __future__ import annotations

import argparse
import dataclasses
import fcntl
import gzip
import hashlib
import lzma
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

# ---------------------------------------------------------------------------
# configuration

META_PACKAGE = "linux-image-amd64"
DEFAULT_TIMEOUT_S = 300.0
EXIT_TIMEOUT = 124
EXIT_VM_ERROR = 125

#: modules the guest needs; their dependencies are resolved from the .ko files.
#: Order matters only for the ones without a dependency relation.
WANTED_MODULES = (
    "virtio_pci",
    "9pnet_virtio",
    "9p",
    "can_raw",
    "can_bcm",
    "can_gw",
    "vcan",
    "vxcan",
)
#: loaded when present, but the VM works without them
OPTIONAL_MODULES = ("virtio_rng", "can_isotp")

#: host environment variables passed into the guest command by default
PASS_ENV = ("PATH", "VIRTUAL_ENV", "PYTHONPATH", "LANG", "LANGUAGE", "LC_ALL", "LC_CTYPE", "TERM")
#: prepended to PATH in the guest so `ip`, `candump` etc. are found
SYSTEM_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"

NINEP_OPTS = "trans=virtio,version=9p2000.L,msize=262144"

# the guest's /init: busybox sh, runs as PID 1 from the initramfs
INIT_SCRIPT = r"""#!/bin/sh
# /init of the stabilizer-hil test VM (generated by tools/vm.py)
export PATH=/bin
/bin/busybox --install -s /bin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
exec </dev/console >/dev/console 2>&1
say() { echo "vm-init: $*"; }
die() { echo "vm-init: FATAL: $*"; sync; poweroff -f; sleep 5; }
say "loading modules"
for m in $(cat /etc/vm-modules); do
    insmod "/lib/modules/$m.ko" || die "insmod $m failed"
done
for m in $(cat /etc/vm-modules-optional); do
    insmod "/lib/modules/$m.ko" 2>/dev/null || say "optional module $m not loaded"
done
mkdir -p /mnt/results /mnt/hosttmp /newroot
mount -t 9p -o __NINEP__ results /mnt/results || die "cannot mount the results share"
[ -r /mnt/results/vm.conf ] || die "no vm.conf in the results share"
# defines RESULTS (host path), SHARES ("tag=path ..."), TMPBINDS ("path ..."), VCANS, ROOT_OPTS
. /mnt/results/vm.conf
mount -t 9p -o "__NINEP__,ro${ROOT_OPTS}" hostroot /newroot || die "cannot mount the host root"
mount -t proc proc /newroot/proc || die "mount proc"
mount -t sysfs sysfs /newroot/sys || die "mount sysfs"
mount -t devtmpfs devtmpfs /newroot/dev || die "mount devtmpfs"
mkdir -p /newroot/dev/pts /newroot/dev/shm
mount -t devpts devpts /newroot/dev/pts
mount -t tmpfs -o mode=1777 tmpfs /newroot/dev/shm
mount -o bind /newroot/tmp /mnt/hosttmp || die "bind the host's /tmp"
mount -t tmpfs -o mode=1777 tmpfs /newroot/tmp || die "mount /tmp"
# host paths under /tmp the command needs (venv, PATH/PYTHONPATH entries): read-only
for p in $TMPBINDS; do
    mkdir -p "/newroot$p" && mount -o bind "/mnt/hosttmp${p#/tmp}" "/newroot$p" \
        || die "cannot bind $p from the host's /tmp"
done
mount -t tmpfs -o mode=0755 tmpfs /newroot/run || say "no tmpfs on /run"
mkdir -p "/newroot$RESULTS" && mount -o bind /mnt/results "/newroot$RESULTS" \
    || die "cannot bind the results share to $RESULTS"
for s in $SHARES; do
    tag=${s%%=*}; path=${s#*=}
    mkdir -p "/newroot$path" 2>/dev/null
    mount -t 9p -o __NINEP__ "$tag" "/newroot$path" || die "cannot mount share $path"
done
ip link set lo up
for v in $VCANS; do
    ip link add dev "$v" type vcan || die "cannot create $v"
    ip link set up "$v" || die "cannot bring up $v"
done
hostname stabilizer-vm
say "ready $(cat /proc/uptime)"
chroot /newroot /bin/sh "$RESULTS/cmd.sh" </dev/null \
    >/mnt/results/stdout 2>/mnt/results/stderr
echo $? >/mnt/results/rc.tmp && mv /mnt/results/rc.tmp /mnt/results/rc
sync
say "done rc=$(cat /mnt/results/rc)"
poweroff -f
sleep 5
""".replace("__NINEP__", NINEP_OPTS)

READY_MARK = "vm-init: ready"
#: SeaBIOS's terminal escapes on the serial console, dropped from the log
_ANSI = re.compile(r"\x1b(\[[0-9;?]*[A-Za-z]|[c78])")


# ---------------------------------------------------------------------------
# errors and results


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


# ---------------------------------------------------------------------------
# paths and small helpers


def cache_root() -> Path:
    env = os.environ.get("STABILIZER_VM_CACHE")
    if env:
        return Path(env).expanduser()
    return Path("~/.cache/stabilizer-hil/vm").expanduser()


def _qemu_binary() -> str | None:
    return shutil.which("qemu-system-x86_64")


def _busybox_candidates() -> list[str]:
    found = [shutil.which("busybox") or "", "/bin/busybox", "/usr/bin/busybox"]
    return [p for p in dict.fromkeys(found) if p and os.path.isfile(p)]


def _is_static_elf(path: str) -> bool:
    """True if `path` is an ELF executable without a program interpreter."""
    try:
        with open(path, "rb") as f:
            head = f.read(64)
            if head[:4] != b"\x7fELF" or head[4] != 2:  # 64-bit only
                return False
            end = "little" if head[5] == 1 else "big"
            phoff = int.from_bytes(head[32:40], end)
            phentsize = int.from_bytes(head[54:56], end)
            phnum = int.from_bytes(head[56:58], end)
            f.seek(phoff)
            table = f.read(phentsize * phnum)
    except OSError:
        return False
    for i in range(phnum):
        if int.from_bytes(table[i * phentsize : i * phentsize + 4], end) == 3:  # PT_INTERP
            return False
    return True


def static_busybox() -> str | None:
    for p in _busybox_candidates():
        if _is_static_elf(p):
            return p
    return None


def _norm(modname: str) -> str:
    return modname.replace("-", "_")


def _log(msg: str) -> None:
    print(f"vm.py: {msg}", file=sys.stderr, flush=True)


class _Lock:
    """flock on a file in the cache, so concurrent prepares don't collide."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(self.fd, fcntl.LOCK_EX)
        return self

    def __exit__(self, *exc):
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


# ---------------------------------------------------------------------------
# kernel: which package, download, unpack, pick modules


def _apt_resolve_kernel_package() -> str:
    """The versioned kernel package linux-image-amd64 points to, from apt's lists."""
    if not shutil.which("apt-cache"):
        raise VMError(
            "apt-cache not found: the kernel comes from the Debian archive (Debian/Ubuntu host)"
        )
    out = subprocess.run(
        ["apt-cache", "depends", META_PACKAGE], capture_output=True, text=True
    ).stdout
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("Depends:"):
            pkg = line.split(":", 1)[1].strip()
            if pkg.startswith("linux-image-"):
                return pkg
    raise VMError(
        f"apt does not know {META_PACKAGE}: run apt-get update "
        "(on a Debian bookworm-like host with the main archive enabled)"
    )


def _cached_kernel_dirs() -> list[Path]:
    root = cache_root()
    if not root.is_dir():
        return []
    return sorted(p.parent for p in root.glob("linux-image-*/vmlinuz"))


def kernel_package(resolve: bool = True) -> str | None:
    """Kernel package in use: $STABILIZER_VM_KERNEL, else the cached one, else apt's."""
    env = os.environ.get("STABILIZER_VM_KERNEL")
    if env:
        return env
    current = cache_root() / "current"
    if current.is_file():
        name = current.read_text().strip()
        if (cache_root() / name / "vmlinuz").is_file():
            return name
    cached = _cached_kernel_dirs()
    if cached:
        return cached[-1].name
    return _apt_resolve_kernel_package() if resolve else None


def _modinfo_depends(ko: bytes) -> list[str]:
    """Dependencies from the .modinfo strings of a module image."""
    i = ko.find(b"\0depends=")
    if i < 0:
        i = ko.find(b"depends=")
        if i != 0:
            return []
    else:
        i += 1
    end = ko.find(b"\0", i)
    value = ko[i + len(b"depends=") : end].decode()
    return [_norm(d) for d in value.split(",") if d]


def _read_module(path: Path) -> bytes:
    """A module image, decompressed (busybox insmod loads plain .ko only)."""
    name = path.name
    data = path.read_bytes()
    if name.endswith(".ko"):
        return data
    if name.endswith(".ko.xz"):
        return lzma.decompress(data)
    if name.endswith(".ko.gz"):
        return gzip.decompress(data)
    if name.endswith(".ko.zst"):
        try:
            import zstandard  # type: ignore[import-not-found]

            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        except ImportError:
            pass
        if shutil.which("zstd"):
            return subprocess.run(
                ["zstd", "-dc", str(path)], capture_output=True, check=True
            ).stdout
        raise VMError(f"{name} is zstd-compressed: apt-get install zstd")
    raise VMError(f"unknown module format {name}")


def resolve_modules(
    tree: Path, wanted: Iterable[str], optional: Iterable[str] = ()
) -> tuple[list[tuple[str, bytes]], list[tuple[str, bytes]]]:
    """Modules to load in order (dependencies first), as (name, image) pairs.

    `tree` is a lib/modules/<version> directory.  Returns (required, optional);
    a missing required module raises VMError, a missing optional one is left out.
    """
    index: dict[str, Path] = {}
    for p in tree.rglob("*.ko*"):
        stem = p.name.split(".ko", 1)[0]
        index.setdefault(_norm(stem), p)
    images: dict[str, bytes] = {}
    order: list[str] = []

    def visit(name: str, stack: tuple[str, ...]) -> None:
        if name in order:
            return
        if name in stack:
            raise VMError(f"module dependency cycle: {' -> '.join(stack + (name,))}")
        if name not in index:
            raise VMError(f"kernel module {name} not found under {tree}")
        if name not in images:
            images[name] = _read_module(index[name])
        for dep in _modinfo_depends(images[name]):
            visit(dep, stack + (name,))
        order.append(name)

    for name in wanted:
        visit(_norm(name), ())
    required = [(n, images[n]) for n in order]
    extra: list[tuple[str, bytes]] = []
    for name in optional:
        name = _norm(name)
        if name in order or name not in index:
            continue
        try:
            before = list(order)
            visit(name, ())
            extra += [(n, images[n]) for n in order if n not in before]
        except VMError:
            continue
    return required, extra


def _fetch_kernel(pkg: str, dest: Path) -> None:
    """apt-get download + dpkg -x `pkg`, keep vmlinuz and the modules in `dest`."""
    for tool, hint in (("apt-get", "a Debian/Ubuntu host"), ("dpkg-deb", "apt-get install dpkg")):
        if not shutil.which(tool):
            raise VMError(f"{tool} not found: needed to fetch the kernel ({hint})")
    with tempfile.TemporaryDirectory(prefix="stabilizer-vm-kernel-") as tmp:
        os.chmod(tmp, 0o777)  # apt's sandbox user _apt writes the .deb here
        _log(f"downloading {pkg} (~70 MB, once) ...")
        r = subprocess.run(["apt-get", "download", pkg], cwd=tmp, capture_output=True, text=True)
        debs = list(Path(tmp).glob("*.deb"))
        if r.returncode != 0 or not debs:
            err = (r.stderr or r.stdout).strip().splitlines()
            err = [e for e in err if not e.startswith("W:")] or err
            raise VMError(
                f"apt-get download {pkg} failed ({err[-1] if err else r.returncode}): "
                "run apt-get update, or pin another version with STABILIZER_VM_KERNEL"
            )
        unpack = Path(tmp) / "x"
        subprocess.run(["dpkg-deb", "-x", str(debs[0]), str(unpack)], check=True)
        vmlinuz = sorted((unpack / "boot").glob("vmlinuz-*"))
        moddirs = sorted((unpack / "lib" / "modules").glob("*")) or sorted(
            (unpack / "usr" / "lib" / "modules").glob("*")
        )
        if not vmlinuz or not moddirs:
            raise VMError(
                f"{pkg} has no /boot/vmlinuz-* or lib/modules/*: not a kernel image package"
            )
        kver = moddirs[0].name
        required, optional = resolve_modules(moddirs[0], WANTED_MODULES, OPTIONAL_MODULES)
        staging = dest.with_name(dest.name + f".new{os.getpid()}")
        shutil.rmtree(staging, ignore_errors=True)
        (staging / "modules").mkdir(parents=True)
        shutil.copyfile(vmlinuz[0], staging / "vmlinuz")
        for name, image in required + optional:
            (staging / "modules" / f"{name}.ko").write_bytes(image)
        (staging / "modules.order").write_text("\n".join(n for n, _ in required) + "\n")
        (staging / "modules.optional").write_text("\n".join(n for n, _ in optional) + "\n")
        (staging / "kver").write_text(kver + "\n")
        config = sorted((unpack / "boot").glob("config-*"))
        if config:
            shutil.copyfile(config[0], staging / "config")
        shutil.rmtree(dest, ignore_errors=True)
        os.replace(staging, dest)
    _log(f"kernel {kver} cached in {dest}")


# ---------------------------------------------------------------------------
# initramfs (cpio "newc", written here so no cpio binary is needed)


def _cpio_entry(
    name: str, mode: int, data: bytes = b"", rdev: tuple[int, int] = (0, 0), ino: int = 0
) -> bytes:
    name_b = name.encode() + b"\0"
    fields = [ino, mode, 0, 0, 1, 0, len(data), 0, 0, rdev[0], rdev[1], len(name_b), 0]
    head = b"070701" + b"".join(b"%08X" % f for f in fields)
    out = head + name_b
    out += b"\0" * (-len(out) % 4)
    out += data
    out += b"\0" * (-len(out) % 4)
    return out


def build_cpio(entries: Sequence[tuple[str, int, bytes, tuple[int, int]]]) -> bytes:
    """A newc cpio archive from (name, mode, data, (rdevmajor, rdevminor)) entries."""
    parts = [_cpio_entry(n, m, d, r, ino=i + 1) for i, (n, m, d, r) in enumerate(entries)]
    parts.append(_cpio_entry("TRAILER!!!", 0))
    blob = b"".join(parts)
    return blob + b"\0" * (-len(blob) % 512)


def _initramfs_inputs(kdir: Path, busybox: str) -> tuple[list, str]:
    required = (kdir / "modules.order").read_text().split()
    optional = (kdir / "modules.optional").read_text().split()
    dirs = ["bin", "dev", "etc", "lib", "lib/modules", "mnt", "newroot", "proc", "sys", "tmp"]
    entries: list = [(d, 0o040755, b"", (0, 0)) for d in dirs]
    entries.append(("dev/console", 0o020600, b"", (5, 1)))
    entries.append(("dev/null", 0o020666, b"", (1, 3)))
    entries.append(("bin/busybox", 0o100755, Path(busybox).read_bytes(), (0, 0)))
    entries.append(("bin/sh", 0o120777, b"busybox", (0, 0)))  # symlink
    entries.append(("init", 0o100755, INIT_SCRIPT.encode(), (0, 0)))
    entries.append(("etc/vm-modules", 0o100644, ("\n".join(required) + "\n").encode(), (0, 0)))
    entries.append(
        ("etc/vm-modules-optional", 0o100644, ("\n".join(optional) + "\n").encode(), (0, 0))
    )
    for name in required + optional:
        data = (kdir / "modules" / f"{name}.ko").read_bytes()
        entries.append((f"lib/modules/{name}.ko", 0o100644, data, (0, 0)))
    h = hashlib.sha256()
    for n, m, d, r in entries:
        h.update(f"{n}\0{m}\0{r}\0{len(d)}\0".encode())
        h.update(d)
    return entries, h.hexdigest()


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
    with _Lock(root / ".lock"):
        if not (kdir / "vmlinuz").is_file() or not (kdir / "modules.order").is_file():
            _fetch_kernel(pkg, kdir)
        initrd = kdir / "initramfs.cpio"
        stamp = kdir / "initramfs.sha256"
        busybox = static_busybox()
        if busybox:
            entries, digest = _initramfs_inputs(kdir, busybox)
            if not initrd.is_file() or not stamp.is_file() or stamp.read_text().strip() != digest:
                _write_atomic(initrd, build_cpio(entries))
                _write_atomic(stamp, (digest + "\n").encode())
                if not quiet:
                    _log(f"initramfs built: {initrd} ({initrd.stat().st_size // 1024} KiB)")
        elif not initrd.is_file():
            raise VMError("no static busybox: apt-get install busybox-static")
        _write_atomic(root / "current", (pkg + "\n").encode())
    return Prepared(pkg, (kdir / "kver").read_text().strip(), kdir / "vmlinuz", initrd)


def vm_available() -> tuple[bool, str]:
    """Can the VM run here?  (ok, one line).  Never boots and never downloads."""
    if os.uname().machine != "x86_64":
        return False, f"host is {os.uname().machine}: the VM harness supports x86_64 hosts only"
    qemu = _qemu_binary()
    if not qemu:
        return False, "qemu-system-x86_64 not found: apt-get install qemu-system-x86"
    try:
        pkg = kernel_package(resolve=False)
    except VMError as e:
        return False, str(e)
    kdir = cache_root() / pkg if pkg else None
    kernel_cached = bool(
        kdir and (kdir / "vmlinuz").is_file() and (kdir / "modules.order").is_file()
    )
    initrd_cached = bool(kdir and (kdir / "initramfs.cpio").is_file())
    if not initrd_cached and not static_busybox():
        return False, "no static busybox for the initramfs: apt-get install busybox-static"
    if kernel_cached:
        state = "cached" if initrd_cached else "cached, initramfs to build"
        return True, f"VM ready: {qemu}, kernel {pkg} ({state} in {cache_root()})"
    for tool, hint in (
        ("apt-get", "the kernel comes from the Debian archive (Debian/Ubuntu host needed)"),
        ("dpkg-deb", "apt-get install dpkg"),
    ):
        if not shutil.which(tool):
            return False, f"kernel not cached and {tool} not found: {hint}"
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


# ---------------------------------------------------------------------------
# running a command in the guest


def _guest_env(env: Mapping[str, str] | None) -> dict[str, str]:
    out = {k: os.environ[k] for k in PASS_ENV if k in os.environ}
    out["HOME"] = "/tmp/home"
    out["STABILIZER_IN_VM"] = "1"
    if env:
        out.update(env)
    path = out.get("PATH", "")
    parts = [p for p in path.split(":") if p]
    for p in SYSTEM_PATH.split(":"):
        if p not in parts:
            parts.append(p)
    out["PATH"] = ":".join(parts)
    return out


def command_script(cmd: Sequence[str], cwd: str, env: Mapping[str, str]) -> str:
    """The /bin/sh script the guest runs in the chroot (also runnable on the host)."""
    lines = ["# generated by tools/vm.py", "set -u"]
    for k, v in env.items():
        if not k.replace("_", "a").isalnum() or k[0].isdigit():
            raise ValueError(f"bad environment variable name {k!r}")
        lines.append(f"export {k}={shlex.quote(v)}")
    lines.append('mkdir -p "$HOME" 2>/dev/null')
    lines.append(f"cd {shlex.quote(cwd)} || exit 125")
    lines.append("exec " + " ".join(shlex.quote(c) for c in cmd))
    return "\n".join(lines) + "\n"


class _Tail:
    """Reads what was appended to a file since last time."""

    def __init__(self, path: Path, sink: Callable[[str], None] | None):
        self.path, self.sink, self.pos = path, sink, 0

    def poll(self) -> None:
        if self.sink is None:
            return
        try:
            with open(self.path, "rb") as f:
                f.seek(self.pos)
                data = f.read()
        except FileNotFoundError:
            return
        if data:
            self.pos += len(data)
            self.sink(data.decode(errors="replace"))


def run_in_vm(
    cmd: Sequence[str],
    cwd: str | os.PathLike | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    env: Mapping[str, str] | None = None,
    *,
    shares: Iterable[str | os.PathLike] = (),
    vcans: Sequence[str] = ("vcan0",),
    stream_stdout: Callable[[str], None] | None = None,
    stream_stderr: Callable[[str], None] | None = None,
    stream_console: Callable[[str], None] | None = None,
    memory_mib: int | None = None,
    cpus: int | None = None,
) -> CompletedRun:
    """Boot the VM, run `cmd` in the host's filesystem view at `cwd` with vcan0 up.

    Returns CompletedRun with the command's exit code and output.  Raises VMTimeout
    if it takes longer than `timeout_s` (QEMU is killed; partial output attached)
    and VMError if the VM cannot be set up or the guest dies without an exit code.
    `env` is added to the default guest environment (see the module docstring);
    `shares` are host directories mounted read-write at the same path.
    The stream_* callbacks get output as it arrives (for live progress).
    """
    if not cmd:
        raise ValueError("empty command")
    cwd = os.path.abspath(os.fspath(cwd) if cwd is not None else os.getcwd())
    if not os.path.isdir(cwd):
        raise VMError(f"cwd {cwd} is not a directory")
    ok, why = vm_available()
    if not ok:
        raise VMError(why)
    prep = prepare(quiet=True)
    qemu = _qemu_binary()
    assert qemu
    for v in vcans:
        if not v or not all(c.isalnum() or c in "_-." for c in v) or len(v) > 15:
            raise ValueError(f"bad interface name {v!r}")

    share_paths = [os.path.abspath(os.fspath(s)) for s in shares]
    tmp_root = os.path.realpath("/tmp")
    real_cwd = os.path.realpath(cwd)
    if (real_cwd == tmp_root or real_cwd.startswith(tmp_root + "/")) and not any(
        real_cwd == s or real_cwd.startswith(s.rstrip("/") + "/") for s in share_paths
    ):
        share_paths.append(real_cwd)
    for s in share_paths:
        if not os.path.isdir(s):
            raise VMError(f"share {s} is not a directory")
        if any(c in s for c in " \t\n'\"\\$`,="):
            raise VMError(f"share path {s!r} has characters the guest init cannot handle")
    share_paths = sorted(dict.fromkeys(share_paths), key=len)
    genv = _guest_env(env)
    tmp_binds = _tmp_binds(cmd, genv, share_paths, tmp_root)

    root_user = os.geteuid() == 0
    rw_model = "passthrough" if root_user else "none"
    results = Path(tempfile.mkdtemp(prefix="stabilizer-vm-"))
    results_path = os.path.realpath(results)
    try:
        os.chmod(results, 0o755)
        genv["STABILIZER_VM_RESULTS"] = results_path
        (results / "cmd.sh").write_text(command_script(list(cmd), cwd, genv))
        conf = [
            f"RESULTS={shlex.quote(results_path)}",
            "SHARES=" + shlex.quote(" ".join(f"share{i}={p}" for i, p in enumerate(share_paths))),
            "TMPBINDS=" + shlex.quote(" ".join(tmp_binds)),
            "VCANS=" + shlex.quote(" ".join(vcans)),
            # the host root is not written during the run: let the guest cache it
            "ROOT_OPTS=,cache=loose",
        ]
        (results / "vm.conf").write_text("\n".join(conf) + "\n")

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
        tails = [_Tail(results / "stdout", stream_stdout), _Tail(results / "stderr", stream_stderr)]
        timed_out = _wait_streaming(proc, tails, t0 + timeout_s, proc.kill)
        reader.join(timeout=5)
        for t in tails:
            t.poll()
        total = time.monotonic() - t0
        console = "".join(console_chunks)
        stdout = _read_text(results / "stdout")
        stderr = _read_text(results / "stderr")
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
    finally:
        shutil.rmtree(results, ignore_errors=True)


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
                return False, "no CAN in this kernel (AF_CAN: errno 97): use the VM (tools/vm.py)"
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
    stream_stdout: Callable[[str], None] | None = None,
    stream_stderr: Callable[[str], None] | None = None,
    **_vm_only: object,
) -> CompletedRun:
    """run_in_vm's twin for a host that has vcan itself: same env/cwd/result, no VM.

    VM-only arguments (shares, vcans, console, memory, cpus) are accepted and ignored.
    """
    if not cmd:
        raise ValueError("empty command")
    cwd = os.path.abspath(os.fspath(cwd) if cwd is not None else os.getcwd())
    full_env = dict(os.environ)
    guest = _guest_env(env)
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
        tails = [_Tail(out_p, stream_stdout), _Tail(err_p, stream_stderr)]
        timed_out = _wait_streaming(proc, tails, t0 + timeout_s,
                                    lambda: os.killpg(proc.pid, 9))
        for t in tails:
            t.poll()
        stdout, stderr = _read_text(out_p), _read_text(err_p)
        if timed_out:
            raise VMTimeout(
                f"timeout: the command did not finish within {timeout_s:g} s (host mode); killed",
                "", stdout, stderr,
            )  # fmt: skip
        rc = proc.returncode if proc.returncode >= 0 else 128 - proc.returncode
        return CompletedRun(rc, stdout, stderr, "", 0.0, time.monotonic() - t0)


def _wait_streaming(proc: subprocess.Popen, tails: list, deadline: float,
                    kill: Callable[[], None]) -> bool:
    """Wait for ``proc`` while streaming its output tails; past ``deadline`` (monotonic)
    call ``kill`` and reap it. True when it had to be killed."""
    while True:
        try:
            proc.wait(timeout=0.1)
            return False
        except subprocess.TimeoutExpired:
            pass
        for t in tails:
            t.poll()
        if time.monotonic() > deadline:
            kill()
            proc.wait()
            return True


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


def _under(path: str, root: str) -> bool:
    return path == root or path.startswith(root.rstrip("/") + "/")


def _tmp_binds(
    cmd: Sequence[str], env: Mapping[str, str], shares: Sequence[str], tmp_root: str
) -> list[str]:
    """Host dirs under /tmp the command needs, to bind read-only over the guest's tmpfs.

    The guest's /tmp is a fresh tmpfs, which would hide e.g. a venv or a checkout
    under the host's /tmp: the venv, PATH and PYTHONPATH entries and the command's
    own directory are carried through (read-only) when they lie there.
    """
    candidates = [env.get("VIRTUAL_ENV", "")]
    candidates += env.get("PATH", "").split(":") + env.get("PYTHONPATH", "").split(":")
    if os.path.isabs(cmd[0]):
        candidates.append(os.path.dirname(cmd[0]))
    out: list[str] = []
    for c in candidates:
        if not c or not os.path.isabs(c):
            continue
        real = os.path.realpath(c)
        if not _under(real, tmp_root) or real == tmp_root or not os.path.isdir(real):
            continue
        if any(_under(real, s) for s in shares) or any(_under(real, b) for b in out):
            continue
        if any(ch in real for ch in " \t\n'\"\\$`,="):
            continue
        out = [b for b in out if not _under(b, real)] + [real]
    if tmp_root != "/tmp":
        return []  # /tmp is a symlink on this host: nothing sensible to bind
    return sorted(out, key=len)


def _read_text(path: Path) -> str:
    try:
        return path.read_bytes().decode(errors="replace")
    except FileNotFoundError:
        return ""


# ---------------------------------------------------------------------------
# CLI


def _parse_env(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"vm.py: -e wants NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k] = v
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="tools/vm.py",
        description=__doc__.split("\n\n", 1)[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="{check,prepare,run}")
    c = sub.add_parser("check", help="one line: can the VM run here, and what is missing")
    c.add_argument(
        "--host",
        action="store_true",
        help="check instead whether this host has SocketCAN + vcan0 itself",
    )
    p = sub.add_parser(
        "prepare",
        help="fetch the kernel and build the initramfs into the cache (idempotent)",
        description="Fetch the kernel package, unpack it and build the initramfs into the "
        f"cache ({cache_root()}).  Does nothing when it is all cached.",
    )
    p.add_argument("--print-dir", action="store_true", help="print the kernel cache dir at the end")
    r = sub.add_parser(
        "run",
        help="boot, run CMD in the guest with vcan0 up, exit with its code",
        description="Boot the VM and run CMD ... inside it (host root read-only, /tmp a tmpfs,\n"
        "vcan0 up), printing its stdout/stderr as it runs.  Exits with CMD's exit code,\n"
        f"{EXIT_TIMEOUT} on timeout, {EXIT_VM_ERROR} when the VM could not run it.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  tools/vm.py run -- ip link show vcan0\n"
        "  tools/vm.py run --cwd /work/main -e PYTHONPATH=/work/main -- python -m pytest -q tests\n"
        "  tools/vm.py run --share /tmp/out -- sh -c 'candump -L -T 2000 vcan0 > /tmp/out/log'",
    )
    r.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"seconds for boot + command (default {DEFAULT_TIMEOUT_S:g}); then QEMU is killed",
    )
    r.add_argument(
        "--cwd", default=None, metavar="DIR", help="working directory (default: the current one)"
    )
    r.add_argument(
        "-e",
        "--env",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="extra environment variable for CMD (repeatable)",
    )
    r.add_argument(
        "--share",
        action="append",
        default=[],
        metavar="DIR",
        help="host directory writable in the guest at the same path (repeatable)",
    )
    r.add_argument(
        "--vcan",
        action="append",
        default=None,
        metavar="NAME",
        help="vcan interface to create (repeatable; default vcan0)",
    )
    r.add_argument("--console", action="store_true", help="also show the guest's boot console")
    r.add_argument(
        "--host",
        action="store_true",
        help="no VM: run CMD on this host, which has vcan0 itself (same env and cwd "
        "handling); also STABILIZER_VM_MODE=host",
    )
    r.add_argument("cmd", nargs=argparse.REMAINDER, help="-- CMD ARG ...")
    args = ap.parse_args(argv)

    if args.command == "check":
        ok, why = host_can_available() if args.host else vm_available()
        print(why)
        return 0 if ok else 1
    try:
        if args.command == "prepare":
            ok, why = vm_available()
            if not ok:
                print(f"vm.py: cannot prepare: {why}", file=sys.stderr)
                return 1
            prep = prepare()
            print(f"VM prepared: kernel {prep.package} ({prep.kver}), {prep.vmlinuz.parent}")
            return 0
        cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
        if not cmd:
            ap.error("run needs a command: tools/vm.py run -- CMD ...")

        def out(s: str) -> None:
            sys.stdout.write(s)
            sys.stdout.flush()

        def err(s: str) -> None:
            sys.stderr.write(s)
            sys.stderr.flush()

        runner = run_on_host if args.host or can_mode() == "host" else run_in_vm
        res = runner(
            cmd, cwd=args.cwd, timeout_s=args.timeout, env=_parse_env(args.env),
            shares=args.share, vcans=args.vcan or ["vcan0"],
            stream_stdout=out, stream_stderr=err,
            stream_console=err if args.console else None,
        )  # fmt: skip
        if not res.console:
            _log(f"exit {res.returncode} (on the host, {res.total_s:.1f} s)")
        else:
            boot = f"{res.boot_s:.1f} s" if res.boot_s is not None else "?"
            _log(f"exit {res.returncode} (boot {boot}, total {res.total_s:.1f} s)")
        return res.returncode
    except VMTimeout as e:
        tail = "\n".join(e.console.splitlines()[-10:])
        print(f"vm.py: {e}" + (f"\n--- console tail ---\n{tail}" if tail else ""), file=sys.stderr)
        return EXIT_TIMEOUT
    except VMError as e:
        print(f"vm.py: {e}", file=sys.stderr)
        return EXIT_VM_ERROR


if __name__ == "__main__":
    sys.exit(main())
