"""Throwaway QEMU VM with a real Linux kernel and vcan, for the SocketCAN tests.

Many machines (containers, CI runners) have no CAN in their kernel: AF_CAN fails
with errno 97 and ``ip link add ... type vcan`` says "Unknown device type".  This
tool boots a stock Debian kernel (which has vcan) under QEMU/TCG, shares the
host's own root filesystem into the guest read-only over 9p, brings up vcan0 and
runs one command there with ``chroot``, so the command sees the same files, the
same venv and the same repo as on the host -- only the kernel is different.

Subcommands (``python tools/vm SUBCOMMAND --help`` for details):

  check     one line: can the VM run here, and if not what is missing and how
            to get it.  Exit 0 when it can, 1 when it cannot.  Never boots.
  prepare   fetch the kernel package (``apt-get download``), unpack it, pick the
            modules and build the initramfs into the cache.  Idempotent: a rerun
            with a warm cache does nothing.  ``run`` calls it on its own.
  run       boot, run ``CMD ...`` inside the guest with vcan0 up, stream its
            stdout/stderr, exit with CMD's exit code.

Examples::

  python tools/vm check
  python tools/vm run -- ip -details link show vcan0
  python tools/vm run --cwd /work/main -- python -m pytest tests/vm -k inside
  python tools/vm run --timeout 600 -- sh -c 'candump -L vcan0 & cansend vcan0 123#01; sleep 1'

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

# The package, one idea a module: kernel.py (the Debian kernel package and its modules),
# initramfs.py (busybox, /init, the cpio), cache.py and prepare.py (the cache, whether the
# VM can run, filling it), guest.py (the command's env, cwd and script), qemu.py (booting
# the guest and running the command), host.py (the same on a host with vcan, and choosing
# between the two), streaming.py (following a command's output files), cli.py (the
# command line; __main__.py makes ``python tools/vm`` run it).

from __future__ import annotations

from .cache import cache_root
from .common import (
    DEFAULT_TIMEOUT_S,
    EXIT_TIMEOUT,
    EXIT_VM_ERROR,
    CompletedRun,
    VMError,
    VMTimeout,
)
from .guest import PASS_ENV, SYSTEM_PATH, command_script, guest_env
from .host import can_available, can_mode, host_can_available, run_can, run_on_host
from .initramfs import INIT_SCRIPT, READY_MARK, build_cpio, is_static_elf, static_busybox
from .kernel import (
    META_PACKAGE,
    OPTIONAL_MODULES,
    WANTED_MODULES,
    kernel_package,
    modinfo_depends,
    resolve_modules,
)
from .prepare import Prepared, prepare, vm_available
from .qemu import run_in_vm

__all__ = [
    "DEFAULT_TIMEOUT_S",
    "EXIT_TIMEOUT",
    "EXIT_VM_ERROR",
    "INIT_SCRIPT",
    "META_PACKAGE",
    "OPTIONAL_MODULES",
    "PASS_ENV",
    "READY_MARK",
    "SYSTEM_PATH",
    "WANTED_MODULES",
    "CompletedRun",
    "Prepared",
    "VMError",
    "VMTimeout",
    "build_cpio",
    "cache_root",
    "can_available",
    "can_mode",
    "command_script",
    "guest_env",
    "host_can_available",
    "is_static_elf",
    "kernel_package",
    "modinfo_depends",
    "prepare",
    "resolve_modules",
    "run_can",
    "run_in_vm",
    "run_on_host",
    "static_busybox",
    "vm_available",
]
