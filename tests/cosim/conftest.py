"""Fixtures of the other-tool tests: the quick scenario with 5 UH exchanges and our master's run of it."""
from __future__ import annotations

import pytest


def with_uh_exchanges(scenario, n: int):
    """The scenario with UH coupling and ``n`` exchange steps."""
    data = scenario.model_dump()
    data["coupling"] = {"method": "uh", "exchange_steps": n}
    new = type(scenario).model_validate(data)
    new._base_dir = scenario._base_dir
    return new


@pytest.fixture(scope="session")
def uh5(quick_scenario):
    return with_uh_exchanges(quick_scenario, 5)


@pytest.fixture(scope="session")
def ours_uh5(built_fmus, uh5):
    """Our master's UH run of ``uh5`` on the built FMUs."""
    from ballscrew_cosim.coupling.fmu_sides import make_fmu_sides
    from ballscrew_cosim.coupling.master import run_coupling

    thermal, mechanical, _ = make_fmu_sides(uh5, next(iter(built_fmus.values())).parent)
    try:
        return run_coupling(uh5, thermal, mechanical)
    finally:
        thermal.close()
        mechanical.close()
