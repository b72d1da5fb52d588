"""The result folder of a run: checked before the run, filled beside it, moved into place at the end
(:class:`OutputFolder`); ``out`` always holds one run's complete files, or the previous run's, or
does not exist.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import errno
import fcntl
import os
import secrets
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ballscrew_rig import UserInputError

from .files import is_no_space, no_space_error

RUN_FILES = frozenset({"timeseries.csv", "exchanges.csv", "scenario.resolved.yaml", "summary.json", "report.html"})
"""The files ``ballscrew run`` writes at the top of its folder."""
RUN_PLOT_DIR, RUN_PLOT_SUFFIXES = "plots", (".png", ".gif")


@dataclass(frozen=True)
class FolderKind:
    """What a command writes into its folder: the files at the top, and subfolders with the
    suffixes of the files inside them; ``what`` names the command in messages ("a previous run's folder")."""

    what: str
    files: frozenset[str]
    folders: dict[str, tuple[str, ...]] = field(default_factory=dict)


RUN = FolderKind("run", RUN_FILES, {RUN_PLOT_DIR: RUN_PLOT_SUFFIXES})
CONVERGENCE = FolderKind("convergence study", frozenset({"convergence.json", "convergence.png"}))
MECHANICAL_CALIBRATION = FolderKind(
    "mechanical calibration", frozenset({"result.json", "fit_table.csv", "rig_overlay.yaml", "fit.png"}))


def _kind(path: Path) -> str:
    if path.is_symlink():
        return "a symbolic link"
    if path.is_dir():
        return "a folder"
    return "a file" if path.is_file() else "a special file"


def _foreign_entry(out: Path, folder_kind: FolderKind = RUN) -> tuple[Path, str] | None:
    """The first entry of ``out`` the command of ``folder_kind`` does not write (name or kind), or None."""
    for entry in sorted(out.iterdir()):
        if entry.name.startswith(".nfs"):
            continue
        kind = _kind(entry)
        if entry.name in folder_kind.files and kind == "a file":
            continue
        if entry.name in folder_kind.folders and kind == "a folder":
            suffixes = folder_kind.folders[entry.name]
            for inner in sorted(entry.iterdir()):
                if not (inner.suffix in suffixes and _kind(inner) == "a file"):
                    return inner, _kind(inner)
            continue
        return entry, kind
    return None


def _exchange(a: Path, b: Path) -> bool:
    """Swap the two paths atomically (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError, TypeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):  # file system without the exchange
        return False
    raise OSError(err, os.strerror(err), str(b))


class FolderLock:
    """An exclusive ``fcntl.flock`` on ``.<name>.lock`` beside ``folder``; a second holder fails at once.

    The lock file stays (removing it would let a third process lock a new file while the second
    still waits on the old one); closing the descriptor, or the process ending, releases the lock.
    """

    def __init__(self, folder: Path, what: str = "run") -> None:
        self.folder, self.what = folder, what
        self._fd: int | None = None

    def __enter__(self) -> "FolderLock":
        lock_path = self.folder.parent / f".{self.folder.name}.lock"
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as exc:
            raise UserInputError(f"output folder '{self.folder}' cannot be written ({exc.strerror}: "
                                 f"'{lock_path}'); allowed: a folder you can write to") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
            os.close(fd)
            raise UserInputError(f"output folder '{self.folder}' is being written by another {self.what} (process "
                                 f"{holder}); allowed: wait for it to finish, or choose another --out") from None
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        except OSError as exc:
            os.close(fd)
            raise UserInputError(f"output folder '{self.folder}' cannot be written ({exc.strerror}: "
                                 f"'{lock_path}'); allowed: a folder you can write to, on a file system with "
                                 "free space") from None
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


class OutputFolder:
    """Lock, check and stage the result folder ``out``.

    ``out`` always holds one run's complete files, or the previous run's, or does not exist:

    - before the simulation, :class:`OutputFolder` takes an exclusive lock (``fcntl.flock``) on the file
      ``.<name>.lock`` beside ``out`` (a second run into the same folder fails at once with one message;
      it does not wait), checks that ``out`` is new, empty or a previous run's folder (only the files a
      run writes; anything else is refused rather than deleted) and creates the staging folder
      ``.<name>.partial-<pid>-<hex>`` beside ``out`` (same file system, so the final move is a rename);
      a folder that cannot be written fails here, before any simulation;
    - the run writes into the staging folder; :meth:`OutputFolder.commit` exchanges it with the previous
      folder in one atomic rename (Linux ``renameat2(RENAME_EXCHANGE)``; elsewhere two renames) and
      removes the previous files, so a rerun leaves no stale plots;
    - an interrupted or failed run removes its staging folder; one killed with SIGKILL leaves it, and
      the next run into ``out`` removes it (under the lock, so it is not another run's).

    Folders and files are created with the modes the umask gives (no ``mkdtemp``/``mkstemp``, which
    make 0700/0600).

    Use as a context manager: ``with OutputFolder(out) as folder: write into folder.staging; folder.commit()``.
    Leaving the block without :meth:`commit` (an exception, Ctrl-C) removes the staging folder.
    """

    def __init__(self, out: Path | str, kind: FolderKind = RUN) -> None:
        out = Path(out)
        self.out = out.resolve() if out.is_symlink() else Path(os.path.abspath(out))
        self.parent = self.out.parent
        self.kind = kind
        self.staging: Path | None = None
        self._lock = FolderLock(self.out, kind.what)
        self._committed = False

    def _refuse(self, what: str) -> UserInputError:
        return UserInputError(f"output folder '{self.out}' {what}; allowed: a new folder, an empty one or "
                              f"a previous {self.kind.what}'s folder (it is replaced as a whole) that you can write to")

    def __enter__(self) -> "OutputFolder":
        if not self.out.name or self.out == self.parent:
            raise self._refuse("is the root folder")
        if self.out.exists() and not self.out.is_dir():
            raise self._refuse(f"is {_kind(self.out)}, not a folder")
        try:
            self.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise self._refuse(f"cannot be created ({exc.strerror} at '{exc.filename or self.parent}')") from None
        self._lock.__enter__()
        try:
            self._check_and_stage()
        except BaseException:
            self._lock.__exit__()
            raise
        return self

    def _check_and_stage(self) -> None:
        if self.out.is_dir():
            foreign = _foreign_entry(self.out, self.kind)
            if foreign is not None:
                path, kind = foreign
                raise self._refuse(f"holds '{path.relative_to(self.out)}' ({kind}), which no {self.kind.what} writes")
            if not os.access(self.out, os.W_OK | os.X_OK):
                raise self._refuse("is not writable")
        for stale in self.parent.glob(f".{self.out.name}.partial-*"):  # a killed run's (we hold the lock)
            shutil.rmtree(stale, ignore_errors=True)
        staging = self.parent / f".{self.out.name}.partial-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            staging.mkdir()  # mode from the umask
            probe = staging / ".probe"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            shutil.rmtree(staging, ignore_errors=True)
            raise self._refuse(f"cannot be written ({exc.strerror} in '{self.parent}')") from None
        self.staging = staging

    def commit(self) -> Path:
        """Move the staging folder into place (replacing a previous run's folder as a whole)."""
        from .interrupts import deferred

        assert self.staging is not None, "commit() outside the with block"
        with deferred():  # a signal now lands after the move, not between the renames
            self._move_into_place()
        return self.out

    def _move_into_place(self) -> None:
        if self.out.exists():
            if _exchange(self.staging, self.out):
                shutil.rmtree(self.staging)  # now the previous run's files
            else:
                old = self.parent / f".{self.out.name}.old-{os.getpid()}-{secrets.token_hex(4)}"
                os.rename(self.out, old)
                os.rename(self.staging, self.out)
                shutil.rmtree(old)
        else:
            os.rename(self.staging, self.out)
        self._committed = True

    def __exit__(self, exc_type, exc, tb) -> None:  # noqa: ANN001
        from .interrupts import deferred

        try:
            with deferred():  # a second Ctrl-C does not leave half a staging folder
                if not self._committed and self.staging is not None:
                    shutil.rmtree(self.staging, ignore_errors=True)
        finally:
            self._lock.__exit__()
        if is_no_space(exc):  # the staging folder is gone: the previous folder is as it was
            kept = "the previous folder is kept as it was" if self.out.exists() else "nothing was written"
            raise no_space_error(self.out, exc, kept) from None

    def relocate(self, data: Any) -> Any:  # noqa: ANN401
        """``data`` (nested dicts, lists, strings) with the staging folder's path replaced by the final
        folder's, for results that name the files they wrote."""
        assert self.staging is not None, "relocate() outside the with block"
        if isinstance(data, dict):
            return {k: self.relocate(v) for k, v in data.items()}
        if isinstance(data, (list, tuple)):
            return type(data)(self.relocate(v) for v in data)
        if isinstance(data, str):
            return data.replace(str(self.staging), str(self.out))
        return data


def output_file_path(option: str, value: str) -> Path:
    """A file a command will write (``option`` its command-line flag): its folder must exist and it
    must not be a folder.

    Raises
    ------
    UserInputError
        Naming the option, the value and what is allowed.
    """
    path = Path(value)
    if path.is_dir():
        raise UserInputError(f"{option} '{value}' is a folder; allowed: a file path")
    if not path.parent.is_dir():
        raise UserInputError(f"{option} '{value}': the folder '{path.parent}' does not exist; allowed: a file in "
                             "an existing folder")
    return path
