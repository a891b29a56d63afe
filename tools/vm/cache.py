"""The cache directory (kernel, modules, initramfs): where it is, locking, atomic writes."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


def cache_root() -> Path:
    env = os.environ.get("STABILIZER_VM_CACHE")
    if env:
        return Path(env).expanduser()
    return Path("~/.cache/stabilizer-hil/vm").expanduser()


class Lock:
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


def write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)
