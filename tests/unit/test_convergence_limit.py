"""``ballscrew convergence``'s bookkeeping on synthetic runs: the Richardson limit and the exchanges
each algorithm needs, and no verdict when the finest UH runs turn back.

Oracles: Richardson extrapolation of q(h) = q* + C h^p from three steps h, h/2, h/4 recovers q*
and p exactly (up to round-off, 1e-9 asked); a sequence whose differences change sign has no
asymptotic limit, so a study must not claim an exchange count (the finest run would meet a
"limit" equal to itself by construction). The non-monotone values are those measured on
``wzl_500rpm_scaled_uh`` (benchmarks/README.md): UH 10, 20, 40 at 0.123, 0.132, 0.017 um error.
"""
from __future__ import annotations

import pytest
from ballscrew_cosim import convergence


class _Scenario:
    name = "synthetic"
    duration_s = 10800.0

    class coupling:
        class iteration:
            torque_tolerance_Nm, temperature_tolerance_K, max_iterations = 1e-3, 1e-3, 5

    class thermal:
        time_increment_s = 1.0


def _study(monkeypatch, displacement_of_exchanges):
    def run_one(scenario, algorithm, backend):
        n = getattr(algorithm, "exchange_steps", None) or 1000   # Iterative and Adaptive: no fixed count
        value = displacement_of_exchanges(algorithm.name, n)
        return {"algorithm": algorithm.name, "exchanges": n, "mechanical_solves": n + 2, "wall_time_s": 0.0,
                "stats": {}, "values": {"displacement_warm_um@1000N": value, "T1_degC": 30.0}}

    monkeypatch.setattr(convergence, "run_one", run_one)
    return convergence.convergence_study(_Scenario(), [10, 20, 40])


@pytest.mark.parametrize("order, coefficient", [(1.0, 0.8), (2.0, 30.0)])
def test_richardson_limit_of_a_power_law_sequence_and_the_exchanges_needed(monkeypatch, order, coefficient):
    """q(N) = 2 + C / N^p: the limit 2.0 and the order p exactly; UH 40 is C / 40^p off (0.02 and
    0.019 um here), more than the 0.01 um asked, so UH needs more than 40 exchanges."""
    study = _study(monkeypatch, lambda name, n: 2.0 + coefficient / n ** order)
    row = study["quantities"]["displacement_warm_um@1000N"]
    assert row["richardson"] == pytest.approx(2.0, abs=1e-9)
    assert row["observed_order"] == pytest.approx(order, abs=1e-9)
    assert study["limit_unreliable"] == []
    assert study["exchanges_needed"]["uh"] is None
    assert study["exchanges_needed"]["adaptive"] == 1000   # the synthetic adaptive run: C / 1000^p off


def test_no_exchanges_needed_when_the_finest_runs_turn_back(monkeypatch):
    errors = {10: 0.122686, 20: 0.131859, 40: 0.016593}
    study = _study(monkeypatch, lambda name, n: 2.0 + errors.get(n, 0.5))
    assert study["limit_unreliable"] == ["displacement_warm_um@1000N"]
    assert all(v is None for v in study["exchanges_needed"].values())
    assert "no limit" in convergence.format_table(study)
