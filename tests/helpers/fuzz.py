"""The fuzzer's budget (issue 13): a small, derandomised (fixed-seed) budget in CI, a deep one with
``pytest --fuzz-long``. Fuzz tests use ``@settings(FUZZ)`` or ``fuzz_settings(...)``; the profile
chosen at start-up sets the number of examples and the deadline."""
from __future__ import annotations

from hypothesis import HealthCheck, settings

CI_EXAMPLES = 25
LONG_EXAMPLES = 1000


def register_profiles(long: bool) -> None:
    common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
                  print_blob=True)
    settings.register_profile("ci", max_examples=CI_EXAMPLES, derandomize=True, database=None, **common)
    settings.register_profile("long", max_examples=LONG_EXAMPLES, derandomize=False, **common)
    settings.load_profile("long" if long else "ci")


def examples(ci: int) -> int:
    """``ci`` examples in CI, scaled up by LONG_EXAMPLES / CI_EXAMPLES with ``--fuzz-long``."""
    return ci * LONG_EXAMPLES // CI_EXAMPLES if settings().max_examples == LONG_EXAMPLES else ci
