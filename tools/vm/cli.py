"""The command line: ``python tools/vm {check,prepare,run}`` (see the package docstring)."""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from . import __doc__ as TOOL_DOC
from .cache import cache_root
from .common import DEFAULT_TIMEOUT_S, EXIT_TIMEOUT, EXIT_VM_ERROR, PROG, VMError, VMTimeout, log
from .host import can_mode, host_can_available, run_on_host
from .prepare import prepare, vm_available
from .qemu import run_in_vm
from .streaming import Sink


def _parse_env(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        if "=" not in item:
            raise SystemExit(f"{PROG}: -e wants NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k] = v
    return out


def _echo_to(stream: TextIO) -> Sink:
    """A stream_* callback that writes to `stream` at once."""

    def write(s: str) -> None:
        stream.write(s)
        stream.flush()

    return write


def _parser() -> argparse.ArgumentParser:
    summary, details = TOOL_DOC.split("\n\n", 1)
    ap = argparse.ArgumentParser(
        prog=PROG,
        description=summary,
        epilog=details,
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
        f"  python {PROG} run -- ip link show vcan0\n"
        f"  python {PROG} run --cwd /work/main -e PYTHONPATH=/work/main -- "
        "python -m pytest -q tests\n"
        f"  python {PROG} run --share /tmp/out -- sh -c 'candump -L -T 2000 vcan0 > /tmp/out/log'",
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
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    args = ap.parse_args(argv)

    if args.command == "check":
        ok, why = host_can_available() if args.host else vm_available()
        print(why)
        return 0 if ok else 1
    try:
        if args.command == "prepare":
            ok, why = vm_available()
            if not ok:
                print(f"{PROG}: cannot prepare: {why}", file=sys.stderr)
                return 1
            prep = prepare()
            print(f"VM prepared: kernel {prep.package} ({prep.kver}), {prep.vmlinuz.parent}")
            return 0
        cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
        if not cmd:
            ap.error(f"run needs a command: python {PROG} run -- CMD ...")

        out, err = _echo_to(sys.stdout), _echo_to(sys.stderr)
        runner = run_on_host if args.host or can_mode() == "host" else run_in_vm
        res = runner(
            cmd, cwd=args.cwd, timeout_s=args.timeout, env=_parse_env(args.env),
            shares=args.share, vcans=args.vcan or ["vcan0"],
            stream_stdout=out, stream_stderr=err,
            stream_console=err if args.console else None,
        )  # fmt: skip
        if not res.console:
            log(f"exit {res.returncode} (on the host, {res.total_s:.1f} s)")
        else:
            boot = f"{res.boot_s:.1f} s" if res.boot_s is not None else "?"
            log(f"exit {res.returncode} (boot {boot}, total {res.total_s:.1f} s)")
        return res.returncode
    except VMTimeout as e:
        tail = "\n".join(e.console.splitlines()[-10:])
        print(f"{PROG}: {e}" + (f"\n--- console tail ---\n{tail}" if tail else ""), file=sys.stderr)
        return EXIT_TIMEOUT
    except VMError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return EXIT_VM_ERROR
