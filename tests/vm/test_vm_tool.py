"""Host-only tests of tools/vm's pieces (no VM, no download: run everywhere)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

vm = sys.modules["stabilizer_tools_vm"]  # the tools/vm package, loaded by conftest.py


def _parse_newc(blob: bytes):
    entries, pos = [], 0
    while True:
        assert blob[pos : pos + 6] == b"070701", pos
        f = [int(blob[pos + 6 + 8 * i : pos + 14 + 8 * i], 16) for i in range(13)]
        mode, size, namesize = f[1], f[6], f[11]
        pos += 110
        name = blob[pos : pos + namesize - 1].decode()
        pos += namesize
        pos += -pos % 4
        data = blob[pos : pos + size]
        pos += size
        pos += -pos % 4
        if name == "TRAILER!!!":
            return entries
        entries.append((name, mode, data, (f[9], f[10])))


def test_cpio_round_trip():
    entries = [
        ("dir", 0o040755, b"", (0, 0)),
        ("dir/file", 0o100644, b"abc", (0, 0)),
        ("dev/console", 0o020600, b"", (5, 1)),
        ("odd-name.ko", 0o100644, bytes(range(256)) * 3, (0, 0)),
    ]
    blob = vm.build_cpio(entries)
    assert len(blob) % 512 == 0
    assert _parse_newc(blob) == entries


def test_modinfo_depends():
    ko = b"\x7fELF....\0license=GPL\0depends=can-dev,virtio\0retpoline=Y\0name=vcan\0"
    assert vm.modinfo_depends(ko) == ["can_dev", "virtio"]
    assert vm.modinfo_depends(b"\0depends=\0name=can\0") == []
    assert vm.modinfo_depends(b"\0name=x\0") == []


def test_resolve_modules_orders_dependencies(tmp_path):
    mods = {
        "a.ko": b"\0depends=b-x,c\0name=a\0",
        "sub/b-x.ko": b"\0depends=c\0name=b_x\0",
        "c.ko": b"\0depends=\0name=c\0",
        "opt.ko": b"\0depends=c\0name=opt\0",
    }
    for name, data in mods.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(data)
    req, opt = vm.resolve_modules(tmp_path, ["a"], ["opt", "missing"])
    assert [n for n, _ in req] == ["c", "b_x", "a"]
    assert [n for n, _ in opt] == ["opt"]
    with pytest.raises(vm.VMError, match="not found"):
        vm.resolve_modules(tmp_path, ["nope"])


def test_command_script_env_cwd_and_exit_code(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path / "h"), "WEIRD": "a 'b' \"c\" $d `e`"}
    script = vm.command_script(
        ["sh", "-c", 'printf "%s|%s" "$WEIRD" "$(pwd)"; exit 7'], str(tmp_path), env
    )
    r = subprocess.run(["/bin/sh", "-c", script], capture_output=True, text=True)
    assert r.returncode == 7
    assert r.stdout == f"a 'b' \"c\" $d `e`|{tmp_path}"
    with pytest.raises(ValueError):
        vm.command_script(["true"], "/", {"BAD-NAME": "x"})


def test_guest_env_has_system_path_and_overrides():
    env = vm.guest_env({"PATH": "/venv/bin", "X": "1"})
    parts = env["PATH"].split(":")
    assert parts[0] == "/venv/bin" and "/usr/sbin" in parts
    assert env["X"] == "1" and env["STABILIZER_IN_VM"] == "1"


def test_check_prints_one_line():
    tool = os.path.dirname(vm.__file__)  # tools/vm: python runs its __main__.py
    r = subprocess.run([sys.executable, tool, "check"], capture_output=True, text=True)
    assert r.returncode in (0, 1)
    assert len(r.stdout.strip().splitlines()) == 1
    ok, why = vm.vm_available()
    assert (r.returncode == 0) == ok and r.stdout.strip() == why


def test_static_elf_detection():
    assert not vm.is_static_elf(__file__)
    bb = vm.static_busybox()
    assert bb is None or vm.is_static_elf(bb)


def test_run_on_host_env_cwd_streams_exit_code(tmp_path):
    seen = []
    r = vm.run_on_host(
        ["sh", "-c", 'echo "$X|$(pwd)"; echo err >&2; exit 5'],
        cwd=tmp_path,
        timeout_s=30,
        env={"X": "a b"},
        stream_stdout=seen.append,
        shares=["ignored"],
    )
    assert (r.returncode, r.stdout, r.stderr) == (5, f"a b|{tmp_path}\n", "err\n")
    assert "".join(seen) == r.stdout


def test_run_on_host_timeout_kills():
    with pytest.raises(vm.VMTimeout):
        vm.run_on_host(["sh", "-c", "sleep 30"], timeout_s=0.5)


def test_host_can_available_is_one_line():
    ok, why = vm.host_can_available()
    assert isinstance(ok, bool) and why and "\n" not in why
