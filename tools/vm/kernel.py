"""The guest kernel: which Debian package, fetching and unpacking it, picking its modules.

The kernel is a stock Debian ``linux-image-*`` package (it has vcan), fetched with
``apt-get download`` and unpacked with ``dpkg-deb``.  Only vmlinuz and the few modules
the guest needs (``WANTED_MODULES`` and their dependencies, read from the .ko files) are
kept, decompressed, in the package's cache directory.
"""

from __future__ import annotations

import gzip
import lzma
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable
from pathlib import Path

from .cache import cache_root
from .common import VMError, log

META_PACKAGE = "linux-image-amd64"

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

#: host tools fetch_kernel() needs, with how to get each
FETCH_TOOLS = (
    ("apt-get", "the kernel comes from the Debian archive (Debian/Ubuntu host needed)"),
    ("dpkg-deb", "apt-get install dpkg"),
)


def missing_fetch_tool() -> str | None:
    """``"TOOL not found: HINT"`` for the first tool of FETCH_TOOLS not on PATH, else None."""
    for tool, hint in FETCH_TOOLS:
        if not shutil.which(tool):
            return f"{tool} not found: {hint}"
    return None


def kernel_cached(kdir: Path) -> bool:
    """Has fetch_kernel() filled `kdir` (a package's cache directory)?"""
    return (kdir / "vmlinuz").is_file() and (kdir / "modules.order").is_file()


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


def _norm(modname: str) -> str:
    return modname.replace("-", "_")


def modinfo_depends(ko: bytes) -> list[str]:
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
        for dep in modinfo_depends(images[name]):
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


def fetch_kernel(pkg: str, dest: Path) -> None:
    """apt-get download + dpkg -x `pkg`, keep vmlinuz and the modules in `dest`."""
    missing = missing_fetch_tool()
    if missing:
        raise VMError(f"cannot fetch the kernel: {missing}")
    with tempfile.TemporaryDirectory(prefix="stabilizer-vm-kernel-") as tmp:
        os.chmod(tmp, 0o777)  # apt's sandbox user _apt writes the .deb here
        log(f"downloading {pkg} (~70 MB, once) ...")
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
    log(f"kernel {kver} cached in {dest}")
