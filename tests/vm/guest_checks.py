"""Runs INSIDE the VM (tools/vm): several harness checks in one boot.

Usage: python tests/vm/guest_checks.py RESULT.json
Writes {check: {"ok": bool, "detail": ...}} to RESULT.json, prints markers on
stdout and stderr, and exits with EXIT_CODE so the host can check that the
exit code comes back.  Nothing here asserts wall-clock timing (TCG is slow).
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import traceback

EXIT_CODE = 42
STDOUT_MARK = "guest-checks: stdout marker"
STDERR_MARK = "guest-checks: stderr marker"


def check_environment():
    return {
        "cwd": os.getcwd(),
        "executable": sys.executable,
        "prefix": sys.prefix,
        "path": os.environ.get("PATH", ""),
        "pythonpath": os.environ.get("PYTHONPATH"),
        "token": os.environ.get("STABILIZER_TEST_TOKEN"),
        "in_vm": os.environ.get("STABILIZER_IN_VM"),
        "uname": os.uname().release,
    }


def check_af_can():
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind(("vcan0",))
    s.close()
    return "AF_CAN raw socket bound to vcan0"


def check_ip_link():
    out = subprocess.run(
        ["ip", "link", "show", "vcan0"], capture_output=True, text=True, check=True
    ).stdout
    flags = out.split("<", 1)[1].split(">", 1)[0].split(",")
    assert "UP" in flags and "LOWER_UP" in flags, out
    assert "link/can" in out, out
    return out.strip()


def check_python_can():
    import can

    a = can.Bus(interface="socketcan", channel="vcan0")
    b = can.Bus(interface="socketcan", channel="vcan0")
    try:
        got = []
        for arb, ext, data in ((0x123, False, [1, 2, 3]), (0x1ABCDE0F, True, list(range(8)))):
            a.send(can.Message(arbitration_id=arb, is_extended_id=ext, data=data))
            m = b.recv(timeout=10.0)
            assert m is not None, "no frame received on the second bus"
            assert (m.arbitration_id, m.is_extended_id, list(m.data)) == (arb, ext, data), m
            got.append(str(m))
        # and back the other way
        t0 = time.monotonic()
        b.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b"\xaa"))
        m = a.recv(timeout=10.0)
        assert m is not None and m.arbitration_id == 0x7FF and bytes(m.data) == b"\xaa", m
        got.append(f"reverse round trip {1e3 * (time.monotonic() - t0):.2f} ms (TCG, not asserted)")
        return got
    finally:
        a.shutdown()
        b.shutdown()


def check_can_utils():
    frame = "1F334455#1122334455667788"
    dump = subprocess.Popen(
        ["candump", "-L", "-n", "1", "vcan0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # candump may not be listening yet: send until it has caught one frame
        deadline = time.monotonic() + 30
        while dump.poll() is None and time.monotonic() < deadline:
            subprocess.run(["cansend", "vcan0", frame], check=True)
            time.sleep(0.2)
        out, err = dump.communicate(timeout=5)
    finally:
        if dump.poll() is None:
            dump.kill()
    assert dump.returncode == 0, (dump.returncode, err)
    line = out.strip().splitlines()[0]
    # "(1712345678.123456) vcan0 1F334455#1122334455667788"
    _, iface, got = line.split()
    assert (iface, got) == ("vcan0", frame), line
    return line


CHECKS = {
    "environment": check_environment,
    "af_can": check_af_can,
    "ip_link": check_ip_link,
    "python_can": check_python_can,
    "can_utils": check_can_utils,
}


def main() -> int:
    out_path = sys.argv[1]
    results = {}
    for name, fn in CHECKS.items():
        try:
            results[name] = {"ok": True, "detail": fn()}
        except Exception:
            results[name] = {"ok": False, "detail": traceback.format_exc()}
    with open(out_path + ".tmp", "w") as f:
        json.dump(results, f, indent=2)
    os.replace(out_path + ".tmp", out_path)
    print(STDOUT_MARK)
    print(STDERR_MARK, file=sys.stderr)
    return EXIT_CODE


if __name__ == "__main__":
    sys.exit(main())
