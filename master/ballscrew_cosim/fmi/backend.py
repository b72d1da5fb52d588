"""One FMI 2.0 or 3.0 co-simulation instance through FMPy, with its status checks and one-line
messages (no call after Error / Fatal or free), and where the FMUs and their unpacked copies live.

The version-specific calls are :mod:`ballscrew_cosim.fmi.calls`; the variables are named by
:mod:`ballscrew_cosim.fmi.variables`.
"""
from __future__ import annotations

import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ballscrew_rig import default_rig_path
from ballscrew_rig.paths import user_cache_dir

from ..files import cached_per_file_version, file_sha256
from .calls import FMI_CALLS, STATUS, FloatVariable, FmuCallError, LogCollector, as_variables


@cached_per_file_version(maxsize=8)
def model_description(fmu_path: str) -> Any:
    """FMPy's parsed modelDescription of an .fmu file, read once per process for each version of the
    file (treated as read only). The two FMI 2.0 FMUs declare 3,083 scalar variables: parsing them
    took 60 ms of every run's instantiation."""
    from fmpy import read_model_description

    return read_model_description(fmu_path)


class FmuInstance:
    """One FMI 2.0 or FMI 3.0 co-simulation instance loaded with FMPy (value references resolved once).

    Parameters
    ----------
    fmu_path
        The .fmu file.
    instance_name
        FMI instance name.
    unzip_dir
        Where the FMU is extracted (default: a temporary folder removed by :meth:`close`).
    """

    def __init__(self, fmu_path: Path, instance_name: str, unzip_dir: Path | None = None) -> None:
        from fmpy import extract

        self.path = Path(fmu_path)
        self.md = model_description(self.path)
        calls = FMI_CALLS.get(self.md.fmiVersion)
        if calls is None:
            raise FmuCallError(f"{self.path}: fmiVersion {self.md.fmiVersion!r}; allowed: "
                               f"{', '.join(FMI_CALLS)} (co-simulation)")
        self.fmi_version = int(self.md.fmiVersion[0])
        self._own_dir = unzip_dir is None
        self.unzip_dir = Path(extract(str(self.path))) if unzip_dir is None else Path(unzip_dir)
        self.log = LogCollector()
        self.failure = ""
        """Set by the first Error / Fatal: the message; every later call is refused (FMI 2.0 and 3.0
        allow only freeing the instance after Error, and no call at all after Fatal)."""
        self._fatal = False
        self.fmu = None
        try:
            self.calls = calls(self.md, self.unzip_dir, instance_name, self.log)
        except Exception as exc:  # noqa: BLE001 - FMPy raises a bare Exception when instantiation returns NULL
            self.close()
            self._fail(4, f"{calls.NAMES['instantiate']} failed: {exc}; {self.log.last_error() or 'no log message'}")
        self.fmu = self.calls.fmu
        self.variables = self.calls.variables
        self.vr = {name: v.valueReference for name, v in self.variables.items()}
        self.time_s = 0.0

    # -- checked raw calls ---------------------------------------------------------------------
    def check(self, status: int, what: str) -> None:
        if status > 1:
            self._fail(status, f"{what} returned {STATUS.get(status, status)}: "
                               f"{self.log.last_error() or 'no log message'}")

    def _fail(self, status: int, text: str) -> None:
        """Raise FmuCallError with one line; after Error or Fatal the instance takes no more calls."""
        message = f"{self.md.modelName}: {' '.join(str(text).split())}"
        if status >= 3 and not self.failure:
            self.failure, self._fatal = message, status >= 4
        raise FmuCallError(message)

    def _raised(self, exc: Exception, what: str) -> None:
        """An FMPy call raised (FMICallException carries the status): one line with the FMU's message."""
        self._fail(getattr(exc, "status", 3), f"{what} failed: {exc}; {self.log.last_error() or 'no log message'}")

    def usable(self, what: str) -> None:
        """Raise FmuCallError instead of calling ``what`` on a freed or failed instance."""
        if self.fmu is None:
            raise FmuCallError(f"{self.md.modelName}: {what} refused: the instance was freed")
        if self.failure:
            raise FmuCallError(f"{self.md.modelName}: {what} refused: the instance failed earlier ({self.failure})")

    def set_parameters(self, values: dict[str, Any]) -> None:
        """Set start values of parameters (before initialisation), by FMI name and declared type."""
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                raise KeyError(f"{self.md.modelName} has no variable '{name}'")
            self.usable(f"setting {name}")
            try:
                self.calls.set_start(var, value)
            except Exception as exc:  # noqa: BLE001 - FMICallException
                self._raised(exc, f"setting {name} = {value!r}")

    def initialize(self, start_time_s: float = 0.0, stop_time_s: float | None = None) -> None:
        self.usable("initialisation")
        try:
            self.calls.initialize(start_time_s, stop_time_s)
        except Exception as exc:  # noqa: BLE001
            self._raised(exc, "initialisation")
        errors = [text for status, text in self.log.messages if status >= 3]
        if errors:
            self._fail(3, errors[-1])
        self.time_s = start_time_s

    def real_setter(self, variables: Sequence[str | FloatVariable]) -> Callable[[Any], None]:
        """A fast setter of these real variables (a name: one scalar): ``setter(values)``, the
        arrays' elements in order."""
        raw, what = self.calls.float_setter(as_variables(variables)), self.calls.NAMES["set_real"]

        def setter(values: Any) -> None:
            self.usable(what)
            self.check(raw(values), what)

        return setter

    def real_getter(self, variables: Sequence[str | FloatVariable]) -> Callable[[], np.ndarray]:
        """A fast getter of these real variables (a name: one scalar): ``getter() -> ndarray``."""
        return self._checked_getter(self.calls.float_getter(as_variables(variables)), self.calls.NAMES["get_real"])

    def _checked_getter(self, raw: Callable[[], tuple[int, Any]], what: str) -> Callable[[], Any]:
        """``raw`` (a prepared read: ``() -> (status, values)``) refused on an unusable instance and
        with its status checked."""

        def getter() -> Any:
            self.usable(what)
            status, values = raw()
            self.check(status, what)
            return values

        return getter

    def _call(self, method: str, *args: Any) -> Any:
        """``self.calls.<method>(*args)`` on a usable instance; what FMPy raises becomes one line."""
        what = self.calls.NAMES[method]
        self.usable(what)
        try:
            return getattr(self.calls, method)(*args)
        except Exception as exc:  # noqa: BLE001 - FMICallException
            self._raised(exc, what)

    def get_integer(self, names: list[str]) -> list[int]:
        """Integer (FMI 2) / Int32 (FMI 3) variables by name."""
        return self._call("get_integer", names)

    def integer_getter(self, names: list[str]) -> Callable[[], list[int]]:
        """A fast getter of these scalar Integer (FMI 2) / Int32 (FMI 3) variables: ``getter() -> list``."""
        return self._checked_getter(self.calls.integer_getter(names), self.calls.NAMES["get_integer"])

    def do_step(self, time_s: float, step_s: float) -> None:
        what = self.calls.NAMES["do_step"]
        self.usable(what)
        status = self.calls.do_step(time_s, step_s)
        if status > 1:  # the message only then (every exchange steps)
            self.check(status, f"{what}(t = {time_s:g}, h = {step_s:g})")
        self.time_s = time_s + step_s

    def get_state(self) -> Any:
        """Get FMU state: the FMU's whole state (free it with :meth:`free_state`)."""
        return self._call("get_state")

    def set_state(self, state: Any) -> None:
        self._call("set_state", state)

    def free_state(self, state: Any) -> None:
        """Free FMUstate; nothing on a freed or failed instance (its states went with it)."""
        if self.fmu is not None and not self.failure and state is not None:
            self.calls.free_state(state)

    def serialize_state(self, state: Any) -> bytes:
        """Serialized state size + serialize state."""
        return self._call("serialize_state", state)

    def deserialize_state(self, data: bytes) -> Any:
        """A state to pass to :meth:`set_state` (free it with :meth:`free_state`)."""
        return self._call("deserialize_state", data)

    def close(self) -> None:
        """Terminate and free the instance; after Error only the free, after Fatal neither
        (the instance is leaked: FMI allows no call on it)."""
        if self.fmu is not None:
            if not self.failure:
                try:
                    self.calls.terminate()
                except Exception:  # noqa: BLE001 - a failed instance may refuse; free it anyway
                    pass
            if not self._fatal:
                self.calls.free()
            self.fmu = None
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


@cached_per_file_version(maxsize=8)
def read_coupling_table(fmu_path: str) -> dict[str, Any]:
    """The coupling-node table embedded in an FMU, read once per process for each version of the file
    (treated as read only)."""
    with zipfile.ZipFile(fmu_path) as zf:
        return json.loads(zf.read("resources/coupling_nodes.json"))



def default_fmu_dir() -> Path:
    """Where ``ballscrew run`` builds and keeps the FMUs: ``<user cache>/fmus`` (see
    :func:`ballscrew_rig.paths.user_cache_dir`); a wheel install has no checkout to write into."""
    return user_cache_dir() / "fmus"



def fmu_dir_for(rig_file: Path) -> Path:
    """FMUs of the shipped rig in ``<user cache>/fmus``, of any other rig in ``<user cache>/fmus/rig-<sha12>``."""
    digest = file_sha256(rig_file)
    if digest == file_sha256(default_rig_path()):
        return default_fmu_dir()
    return default_fmu_dir() / f"rig-{digest[:12]}"




def unpacked_dir(fmu_path: Path) -> Path:
    """The FMU extracted once per content into ``<fmu dir>/.unpacked/<name>-<sha12>/``.

    Reusing one folder lets the thermal model's compiled (numba, ``cache=True``) kernels be cached
    next to the embedded sources, so a new process does not compile them again.
    """
    fmu_path = Path(fmu_path)
    digest = file_sha256(fmu_path)[:12]
    target = fmu_path.parent / ".unpacked" / f"{fmu_path.stem}-{digest}"
    if (target / ".complete").is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.parent / f".{fmu_path.stem}-{os.getpid()}-{os.urandom(4).hex()}"
    tmp.mkdir()  # mode from the umask (mkdtemp made 0700: another user's run could not load the FMU)
    try:
        with zipfile.ZipFile(fmu_path) as zf:
            zf.extractall(tmp)
        (tmp / ".complete").write_text(digest)
    except BaseException:  # a full disk: no half-unpacked copy left in the cache
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    try:
        os.replace(tmp, target)
    except OSError:  # another process was faster: use its folder
        shutil.rmtree(tmp, ignore_errors=True)
    return target
