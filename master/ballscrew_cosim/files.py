"""Files written whole or not at all, with the umask's mode, and one message for a full disk."""
from __future__ import annotations

import errno
import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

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
