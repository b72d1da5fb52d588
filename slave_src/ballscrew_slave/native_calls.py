"""What the native loaders (:mod:`ballscrew_cosim.fmi.native`) call in a slave besides the FMI
library: :func:`take_created_slave` right after an instantiation, and the direct Real gets and sets
of :class:`DirectRealCalls` (``direct_calls.h``) for the calls the front end takes.
"""
from __future__ import annotations

import os
import sys
import threading

import numpy as np

from .access import MAX_PLANS, AccessPlan

_CREATED = threading.local()
"""``slave``: the front end made last on this thread (:func:`take_created_slave`)."""
_LIBRARY_PATH_ENTRIES: set[str] = set()
"""The resources folders the FMI libraries put on ``sys.path`` for the slaves (:func:`take_created_slave`)."""
DIRECT_NOT_DONE, DIRECT_DONE, DIRECT_DONE_LOGGED = 0, 1, 2
"""What :meth:`DirectRealCalls.direct_get_real` / ``direct_set_real`` return: the call was not made (the
native loader makes it through the FMI library), made, or made with messages logged (the loader
passes them on with one call through the library)."""


def take_created_slave():
    """The front end made last on this thread, once (then None): the native loader's handle on the
    slave the FMI library made for the instance being instantiated (the direct calls,
    ``direct_calls.h`` of :mod:`ballscrew_cosim.fmi.native`), which calls this right after. The
    entry module of every FMU exports it.

    pythonfmu and pythonfmu3 insert the FMU's resources folder first on ``sys.path`` at every
    instantiation, there already or not: one entry more per instance, without end in a process that
    instantiates again and again (a calibration, a test suite), and every failed import walks them
    all. So the entry just inserted is dropped here when the same folder follows further on, and
    the folders inserted so that are gone (FMPy and libcosim unpack into temporary folders) leave
    ``sys.path``; no other entry is touched."""
    slave = getattr(_CREATED, "slave", None)
    _CREATED.slave = None
    if slave is not None and sys.path and sys.path[0] == getattr(slave, "resources", None):
        _LIBRARY_PATH_ENTRIES.add(sys.path[0])
        if sys.path[0] in sys.path[1:]:
            del sys.path[0]
        gone = {entry for entry in _LIBRARY_PATH_ENTRIES if not os.path.isdir(entry)}
        if gone:
            sys.path[:] = [entry for entry in sys.path if entry not in gone]
            _LIBRARY_PATH_ENTRIES.difference_update(gone)
    return slave


def made(slave) -> None:
    """Record ``slave`` as the front end made last on this thread (for :func:`take_created_slave`)."""
    _CREATED.slave = slave


class DirectRealCalls:
    """The direct Real gets and sets, mixed into :class:`~ballscrew_slave.rules.FrontEndRules`: they use
    its plans (``_plan``, ``_direct_plans``), its adapter and its refusal state, and the library's
    ``log_queue``."""

    def direct_get_real(self, vrs, values) -> int:
        """fmi2GetReal / fmi3GetFloat64 from the native loader without the FMI library (``direct_calls.h``).

        ``vrs`` and ``values`` are the host's arrays as memory (value references as uint32, the values
        as float64, written here), valid during the call only: nothing here keeps a view of them.
        Only a call the front end would take is made (:data:`DIRECT_DONE`, or
        :data:`DIRECT_DONE_LOGGED` when it logged, e.g. a failed solve); any other returns
        :data:`DIRECT_NOT_DONE` with nothing logged, and the loader makes it through the library,
        which refuses it with its message (:meth:`_guarded_get`). The library would build a Python
        list of one float per value and one int per value reference (about 0.1 us each)."""
        return self._direct(vrs, values, "Get", self._read_into)

    def _read_into(self, plan: AccessPlan, out: np.ndarray) -> None:
        self.adapter.refresh()
        plan.read_into(out)

    def direct_set_real(self, vrs, values) -> int:
        """fmi2SetReal / fmi3SetFloat64 from the native loader, as :meth:`direct_get_real` (the values
        are copied before use; :meth:`_guarded_set` for any call not made here)."""
        return self._direct(vrs, values, "Set", lambda plan, data: plan.write(data, float))  # write() copies

    def _direct(self, vrs, values, action: str, apply) -> int:
        """One direct call: ``apply(plan, values as float64)`` for a call the front end takes (what
        :meth:`direct_get_real` returns)."""
        plan = self._direct_plan(vrs, action)
        if plan is None or len(values) != 8 * plan.count:
            return DIRECT_NOT_DONE
        logged = len(self.log_queue)
        try:
            apply(plan, np.frombuffer(values, dtype=np.float64))
        except Exception:  # noqa: BLE001 - the library's path names it (see FrontEndRules)
            return DIRECT_NOT_DONE
        self._refused = 0
        return DIRECT_DONE_LOGGED if len(self.log_queue) > logged else DIRECT_DONE

    def _direct_plan(self, vrs, action: str) -> AccessPlan | None:
        """The plan of a direct call's value references (``vrs``: uint32 memory), or None for a call
        :meth:`_plan` would refuse (made once per list of references, keyed by their bytes)."""
        key = (action, bytes(vrs))
        plan = self._direct_plans.get(key)
        if plan is None:
            function = f"{self.FUNCTION_PREFIX}{action}{self.TYPE_NAME['Real']}"
            plan, message = self._plan(function, np.frombuffer(key[1], dtype=np.uint32).tolist(), "Real")
            if message:
                return None
            if len(self._direct_plans) >= MAX_PLANS:
                self._direct_plans.clear()
            self._direct_plans[key] = plan
        if action == "Set" and plan.fixed and self._initialized:
            return None
        return plan
