"""Fixtures for the tests that run inside the QEMU/vcan VM (tools/vm).

Tests marked ``@pytest.mark.vm`` in this directory are skipped with the one-line
reason from ``vm_available()`` where the VM cannot run, unless
``STABILIZER_REQUIRE_VM=1`` (CI sets it): then they fail with that reason.

``STABILIZER_VM_MODE=host`` runs the same commands directly on a host that has
vcan0 up itself (no QEMU); the skip reason is then host_can_available()'s.

Fixtures:
  vm_tool   the tools/vm package (run_in_vm, CompletedRun, VMError, ...)
  vm_mode   "vm" or "host"
  vm_run    run_in_vm (or run_on_host) with the project's defaults: cwd = repo root, the venv's
            bin first on PATH, PYTHONPATH = repo root, no .pyc writing.
            ``vm_run(["python", "-c", "..."], timeout_s=120, shares=[tmp_path])``
Each call boots a VM (~10 s under TCG): put several checks into one guest
script and bring the results back through a shared tmp dir, as
test_vm_harness.py does.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VM_PKG = REPO / "tools" / "vm"


def _load_vm_tool():
    name = "stabilizer_tools_vm"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(
        name, VM_PKG / "__init__.py", submodule_search_locations=[str(VM_PKG)]
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # dataclasses look their module up here
    spec.loader.exec_module(mod)
    return mod


vm = _load_vm_tool()
_availability: tuple[bool, str] | None = None


def vm_required() -> bool:
    return os.environ.get("STABILIZER_REQUIRE_VM", "") not in ("", "0")


def skip_or_fail(reason: str) -> None:
    if vm_required():
        pytest.fail(f"STABILIZER_REQUIRE_VM=1 but the VM cannot run: {reason}", pytrace=False)
    pytest.skip(reason)


def pytest_runtest_setup(item: pytest.Item) -> None:
    global _availability
    if item.get_closest_marker("vm") is None:
        return
    if _availability is None:
        try:
            _availability = vm.can_available()
        except vm.VMError as e:
            _availability = (False, str(e))
    ok, why = _availability
    if not ok:
        skip_or_fail(why)


@pytest.fixture(scope="session")
def vm_tool():
    return vm


@pytest.fixture(scope="session")
def vm_mode() -> str:
    return vm.can_mode()


@pytest.fixture(scope="session")
def vm_prepared(vm_mode):
    """Kernel + initramfs in the cache (downloads once); skip/fail if that fails."""
    if vm_mode == "host":
        return None
    try:
        return vm.prepare(quiet=True)
    except vm.VMError as e:
        skip_or_fail(f"VM prepare failed: {e}")


def default_guest_env() -> dict[str, str]:
    venv_bin = str(Path(sys.executable).parent)
    path = os.environ.get("PATH", "")
    env = {
        "PATH": venv_bin + (":" + path if path else ""),
        "PYTHONPATH": str(REPO),
        "PYTHONDONTWRITEBYTECODE": "1",
    }
    if os.environ.get("VIRTUAL_ENV") or sys.prefix != sys.base_prefix:
        env["VIRTUAL_ENV"] = os.environ.get("VIRTUAL_ENV", sys.prefix)
    return env


@pytest.fixture(scope="session")
def vm_run(vm_prepared):
    def run(cmd, cwd=REPO, timeout_s=300.0, env=None, **kwargs):
        full_env = default_guest_env()
        if env:
            full_env.update(env)
        return vm.run_can(
            list(map(str, cmd)), cwd=str(cwd), timeout_s=timeout_s, env=full_env, **kwargs
        )

    return run
