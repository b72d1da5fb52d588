"""The two FMI front ends of one model adapter: the same variables, values and rules.

A toy adapter (a first-order lag per array element, y' = (u - y) / tau, stepped exactly) is driven
in Python through the FMI 2.0 front end (pythonfmu) and the FMI 3.0 front end (pythonfmu3) the way
their C wrappers call them. Oracles: the closed-form solution y(t) = u + (y0 - u) exp(-t / tau),
the spec table (names, sizes, causalities), and each rule of ``ballscrew_slave.rules``.
"""
from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from ballscrew_rig.paths import shipped_rigs
from ballscrew_slave.adapter import FmuModelAdapter
from ballscrew_slave.guard import TIME_VALUE_REFERENCE, guarded_slave
from ballscrew_slave.rules import REFUSAL_VALUE_REFERENCE
from ballscrew_slave.spec import VariableSpec, unit_of

N = 5


class LagAdapter(FmuModelAdapter):
    MODEL_IDENTIFIER = "Lag"
    STATE_TAG = b"Lag-state-v1\n"
    description = "first-order lags"

    def __init__(self, resources, log):
        super().__init__(resources, log)
        self.u = np.zeros(N)
        self.y = np.ones(N)
        self.tau = 2.0
        self.mode = "exact"
        self.count = 0

    def variables(self):
        return [
            VariableSpec("u", "Real", "input", "continuous", "input", getter=lambda: self.u,
                         setter=lambda v: setattr(self, "u", v), size=N, unit="K"),
            VariableSpec("tau", "Real", "parameter", "fixed", "time constant", getter=lambda: self.tau,
                         setter=lambda v: setattr(self, "tau", v), unit="s"),
            VariableSpec("mode", "String", "parameter", "fixed", "mode", getter=lambda: self.mode,
                         setter=lambda v: setattr(self, "mode", v)),
            VariableSpec("y", "Real", "output", "continuous", "lag output", getter=lambda: self.y, size=N, unit="K",
                         element_name="cell[{i}].y"),
            VariableSpec("steps", "Integer", "output", "discrete", "steps made", getter=lambda: self.count),
        ]

    def initialise(self):
        if self.tau <= 0:
            raise ValueError(f"parameter tau = {self.tau!r}; allowed: > 0")

    def advance(self, current_time, step_size):
        if not np.all(np.isfinite(self.u)):
            self.log("input u not finite", True)
            return False
        self.y = self.u + (self.y - self.u) * math.exp(-step_size / self.tau)
        self.count += 1
        return True

    def model_state(self):
        return {"y": self.y.copy(), "count": self.count}

    def set_model_state(self, state):
        self.y, self.count = state["y"].copy(), state["count"]


class Lag2(guarded_slave(2)):
    ADAPTER = LagAdapter


class Lag3(guarded_slave(3)):
    ADAPTER = LagAdapter


@pytest.fixture(scope="module")
def resources(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lag_resources")
    shutil.copy(shipped_rigs()["wzl_test_rig"], folder / "rig.yaml")
    (folder / "coupling_nodes.json").write_text(json.dumps({}))
    return folder


def messages(slave) -> str:
    return " | ".join(m.msg for m in slave.log_queue)


def refused(slave) -> int:
    read = slave.get_integer if isinstance(slave, Lag2) else slave.get_int32
    return read([REFUSAL_VALUE_REFERENCE])[0]


def test_fmi2_names_are_the_elements_and_fmi3_the_arrays(resources):
    s2, s3 = Lag2(instance_name="a", resources=str(resources)), Lag3(instance_name="b", resources=str(resources))
    # the library's variable objects are made for the modelDescription only, not per instance
    assert not s2.vars and not s3.vars and refused(s2) == refused(s3) == 0
    names2 = [v.name for v in s2.library_variables().values()]
    names3 = [v.name for v in s3.library_variables().values()]
    # the spec table: 1 refusal variable, N + 1 + 1 + N + 1 FMI 2 scalars; FMI 3 adds `time`, one per spec
    assert names2 == ["fmi_call_refused", *[f"u[{i}]" for i in range(1, N + 1)], "tau", "mode",
                      *[f"cell[{i}].y" for i in range(1, N + 1)], "steps"]
    assert names3 == ["fmi_call_refused", "time", "u", "tau", "mode", "y", "steps"]
    assert s3.vars[TIME_VALUE_REFERENCE].causality.name == "independent"
    assert [d.start for d in s3.vars[5].dimensions] == [str(N)]
    units = unit_of(LagAdapter, resources)
    assert units["u"] == units["u[3]"] == units["cell[2].y"] == "K" and units["tau"] == "s"


@pytest.mark.parametrize("front", [Lag2, Lag3])
def test_steps_follow_the_closed_form_and_state_rolls_back(front, resources):
    s = front(instance_name="x", resources=str(resources))
    fmi3 = front is Lag3
    get, set_ = (s.get_float64, s.set_float64) if fmi3 else (s.get_real, s.set_real)
    u_vrs = [2] if fmi3 else list(range(1, N + 1))
    y_vrs = [5] if fmi3 else list(range(8, 8 + N))
    s.setup_experiment(0.0) if fmi3 else s.setup_experiment(0.0, None, None)
    s.exit_initialization_mode()
    u = np.arange(N, dtype=float)
    set_(u_vrs, list(u))
    assert s.do_step(0.0, 0.5)
    saved = s._get_fmu_state()
    assert s.do_step(0.5, 1.5)
    y = np.array(get(y_vrs))
    expected = u + (1.0 - u) * math.exp(-2.0 / 2.0)  # closed form at t = 2 s, tau = 2 s; exact steps: 1e-15
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-15)
    s._set_fmu_state(s._fmu_state_from_bytes(type(s)._fmu_state_to_bytes(saved)))
    assert s.do_step(0.5, 1.5)  # after the rollback the FMU's time is 0.5 s again
    np.testing.assert_allclose(np.array(get(y_vrs)), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("front", [Lag2, Lag3])
def test_refused_calls_name_the_variable_and_change_nothing(front, resources):
    s = front(instance_name="x", resources=str(resources))
    fmi3 = front is Lag3
    get, set_ = (s.get_float64, s.set_float64) if fmi3 else (s.get_real, s.set_real)
    tau_vr = 3 if fmi3 else N + 1
    steps_vr = 6 if fmi3 else 2 * N + 3
    s.setup_experiment(0.0) if fmi3 else s.setup_experiment(0.0, None, None)
    # wrong type: steps is an Integer
    assert math.isnan(get([steps_vr])[0]) and refused(s) == 1
    assert "steps" in messages(s) and ("Int32" if fmi3 else "Integer") in messages(s)
    assert refused(s) == 0  # reading it resets it
    # unknown value reference
    get([999])
    assert refused(s) == 1 and "999" in messages(s)
    # a set with the wrong number of values for an array (FMI 3: one VR, N values)
    if fmi3:
        set_([2], [1.0, 2.0])
        assert refused(s) == 1 and "2 values" in messages(s)
    # a non-finite Real parameter fails initialisation naming it
    set_([tau_vr], [float("nan")])
    s.exit_initialization_mode()
    assert refused(s) == 1 and "tau" in messages(s)
    set_([tau_vr], [2.0])
    s.exit_initialization_mode()
    assert refused(s) == 0
    # fixed after initialisation
    set_([tau_vr], [3.0])
    assert refused(s) == 1 and get([tau_vr]) == [2.0]
    # steps: h <= 0 is a Discard (False, not refused), a wrong communication point is refused
    assert s.do_step(0.0, 0.0) is False and refused(s) == 0
    assert s.do_step(0.0, 1.0)
    assert s.do_step(5.0, 1.0) is False and refused(s) == 1 and "FMU's time is 1.0" in messages(s)
    assert s.do_step(1.0, 1.0)
