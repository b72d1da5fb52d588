"""Files written whole or not at all, with the umask's mode, and one message for a full disk; what is
read from a file once per process for each version of it."""
from __future__ import annotations

import errno
import functools
import hashlib
import os
import secrets
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from ballscrew_rig import UserInputError

NO_SPACE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})
"""A full file system, a full quota, a file larger than the file system allows (write(2))."""


def is_no_space(exc: BaseException) -> bool:
    """True for an OSError that says the device (or the quota) is full."""
    return isinstance(exc, OSError) and exc.errno in NO_SPACE_ERRNOS


def no_space_error(target: Path | str, exc: OSError, kept: str = "nothing partial is left") -> UserInputError:
    """One message for a full disk while writing ``target`` (a folder or a file); ``kept`` says what
    remains as it was."""
    where = f" (writing '{exc.filename}')" if exc.filename else ""
    return UserInputError(f"'{target}' cannot be written: {exc.strerror or 'no space left on device'}{where}; "
                          f"{kept}; allowed: free space on its file system, or an output on another one")


@contextmanager
def reported_if_full(target: Path | str, kept: str = "nothing partial is left") -> Iterator[None]:
    """Turn a full-disk OSError inside the block into :func:`no_space_error` (a user-facing message)."""
    try:
        yield
    except OSError as exc:
        if is_no_space(exc):
            raise no_space_error(target, exc, kept) from None
        raise


def write_text_umask(path: Path, text: str) -> None:
    """Write ``text`` to a new file beside ``path``, fsync it and rename it over ``path`` (mode from the umask)."""
    write_bytes_umask(path, text.encode("utf-8"))


def write_bytes_umask(path: Path, data: bytes) -> None:
    """:func:`write_text_umask` for bytes: ``path`` holds the old content or all of ``data``, never a part."""
    tmp = path.parent / f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A new path beside ``path`` to write to (for writers that take a path: pandas, matplotlib); renamed
    over ``path`` when the block ends, removed if it raises: ``path`` is the old file or the whole new one."""
    tmp = path.parent / f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


T = TypeVar("T")

RECENT_CHANGE_NS = 2_000_000_000
"""A file changed less than this long ago [ns] is read afresh, not from the cache: file systems stamp
the modification time from a clock of a few milliseconds' resolution, so a second change within the
same tick, of the same size and in place, would keep the key (git's "racily clean" index entries)."""


def cached_per_file_version(maxsize: int) -> Callable[[Callable[[str], T]], Callable[[Path | str], T]]:
    """Decorate ``read(path: str)`` to run once per process for each version of the file, keyed by
    its absolute path and the inode, size and modification time it has (``os.stat`` follows links; a
    file moved into place, ``os.replace``, has a new inode). What it returns is shared between
    callers: treat it as read only."""

    def decorate(read: Callable[[str], T]) -> Callable[[Path | str], T]:
        @functools.lru_cache(maxsize=maxsize)
        def cached(path: str, inode: int, size: int, mtime_ns: int) -> T:
            return read(path)

        @functools.wraps(read)
        def get(path: Path | str) -> T:
            st = os.stat(path)
            absolute = os.path.abspath(path)
            if time.time_ns() - st.st_mtime_ns < RECENT_CHANGE_NS:
                return read(absolute)
            return cached(absolute, st.st_ino, st.st_size, st.st_mtime_ns)

        get.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
        return get

    return decorate


@cached_per_file_version(maxsize=1024)
def file_sha256(path: str) -> str:
    """SHA-256 (hex) of a file's content."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def stat_signature(paths) -> tuple | None:
    """(inode, size, modification time) of each file of ``paths`` and of each folder holding one (a
    file added to or removed from a folder changes the folder's time), or None when one of them
    changed in the last :data:`RECENT_CHANGE_NS` or is gone: what was derived from the files may be
    reused while their signature stays the same."""
    now, out = time.time_ns(), []
    for path in sorted({str(p) for p in paths} | {os.path.dirname(str(p)) for p in paths}):
        try:
            st = os.stat(path)
        except OSError:
            return None
        if now - st.st_mtime_ns < RECENT_CHANGE_NS:
            return None
        out.append((path, st.st_ino, st.st_size, st.st_mtime_ns))
    return tuple(out)
