"""A results folder is written by one command at a time: an OS file lock (fcntl), released by the
kernel when its process ends, however it ends (a killed run leaves no stale lock)."""
from __future__ import annotations

import datetime
import fcntl
import os
from contextlib import contextmanager
from pathlib import Path

from ..errors import ConfigError

LOCK = ".hdopt.lock"


@contextmanager
def folder_lock(folder: str | os.PathLike, command: str, option: str = "--out"):
    """Hold the folder's lock while the block writes it; ConfigError (exit 2) naming the process that holds
    it already."""
    folder = Path(folder)
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 4096, 0).decode("utf-8", "replace").strip() or "another process"
        os.close(fd)
        raise ConfigError(option, str(folder), f"is being written by {holder}: wait for it to end, "
                                               "or choose another folder") from None
    try:
        since = datetime.datetime.now().isoformat(timespec="seconds")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"process {os.getpid()} (hdopt {command}, since {since})".encode(), 0)
        yield
    finally:
        os.ftruncate(fd, 0)
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
