"""Files read by path (config files, rule tables, a tip path's CSV): a regular file only (a
FIFO or a device would block or never end), of at most a given size, UTF-8 text; any
problem is one ConfigError line."""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO

from hdsim.params import ConfigError

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def open_regular(path: str | Path, what: str) -> BinaryIO:
    """The regular file ``path`` opened to read bytes; else a ConfigError beginning with
    ``what``. Opened without blocking, so that a FIFO is refused instead of waited on for a
    writer."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise ConfigError(f"{what}: cannot be read ({exc.strerror})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = next((name for test, name in _KINDS if test(mode)), "not a file")
        raise ConfigError(f"{what}: is {kind}, not a regular file")
    return os.fdopen(fd, "rb")


def read_text(path: str | Path, what: str, limit_bytes: int) -> str:
    """The text of the regular file ``path`` (``open_regular``), at most ``limit_bytes``,
    UTF-8; else a ConfigError beginning with ``what``."""
    with open_regular(path, what) as f:
        try:
            raw = f.read(limit_bytes + 1)
        except OSError as exc:
            raise ConfigError(f"{what}: cannot be read ({exc.strerror})") from None
    if len(raw) > limit_bytes:
        raise ConfigError(f"{what}: larger than {size_text(limit_bytes)}")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{what}: not UTF-8 text (byte {exc.start})") from None


def size_text(n_bytes: float) -> str:
    """A size in the unit that reads best: 64 kB, 10 MB, 5.1 GB, 1.3 PB."""
    for unit in ("bytes", "kB", "MB", "GB", "TB"):
        if n_bytes < 1024:
            return f"{n_bytes:.3g} {unit}"
        n_bytes /= 1024
    return f"{n_bytes:.3g} PB"


def check_values(data, what: str, limit: int) -> None:
    """``data`` as YAML loaded it is a tree of at most ``limit`` values (a mapping or a list
    counts as one, each of its keys and values too; a shared, aliased value each time it is
    used), and no value holds itself (``sim: &a [*a]``); else a ConfigError beginning with
    ``what``. The walk stops at the limit, so an alias bomb costs ``limit`` steps at most."""
    count, path = 0, set()                   # ids of the containers being walked, outermost first
    stack: list = [(data, False)]
    while stack:
        value, leaving = stack.pop()
        if leaving:
            path.discard(id(value))
            continue
        count += 1
        if count > limit:
            raise ConfigError(f"{what}: expands to more than {limit} values (YAML aliases?)")
        if isinstance(value, (dict, list)):
            if id(value) in path:
                raise ConfigError(f"{what}: a YAML alias refers to a value that holds it "
                                  "(a value inside itself)")
            path.add(id(value))
            stack.append((value, True))
            items = [*value.keys(), *value.values()] if isinstance(value, dict) else value
            stack.extend((v, False) for v in reversed(items))
