"""Sweep axes: lists, ranges (``{start, stop, num|step}``) and quasi-random samples, and how many
combinations they give (counted from the axis sizes, before any combination is made)."""
from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from typing import Any, Literal

from ballscrew_rig import UserInputError
from ballscrew_rig.validation import StrictModel
from ballscrew_rig.vocabulary import Spacing
from pydantic import (
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

MAX_RUNS = 100_000
MAX_AXIS_VALUES = 10_000


class RangeAxis(StrictModel):
    """Evenly spaced values from ``start`` to ``stop`` (both included): ``num`` values, or every ``step``."""

    start: float = Field(allow_inf_nan=False)
    stop: float = Field(allow_inf_nan=False)
    num: int | None = Field(default=None, ge=2, le=MAX_AXIS_VALUES, description="number of values, ends included")
    step: float | None = Field(default=None, gt=0, allow_inf_nan=False, description="spacing (linear only)")
    spacing: Spacing = "linear"

    @model_validator(mode="after")
    def _one_of(self) -> RangeAxis:
        if (self.num is None) == (self.step is None):
            raise ValueError("allowed: exactly one of 'num' (number of values) or 'step' (their spacing)")
        if self.spacing == "log":
            if self.step is not None:
                raise ValueError("spacing 'log' with 'step'; allowed: 'num' with spacing 'log'")
            if not (self.start > 0 and self.stop > 0):
                raise ValueError(f"spacing 'log' from {self.start} to {self.stop}; allowed: start and stop > 0")
        if self.step is not None:
            n = (self.stop - self.start) / self.step
            if n < 0 or n > MAX_AXIS_VALUES:
                raise ValueError(f"step {self.step} from {self.start} to {self.stop} gives {n:.0f} values; "
                                 f"allowed: stop >= start and at most {MAX_AXIS_VALUES} values")
        return self

    def values(self) -> list[float]:
        if self.step is not None:
            n = math.floor((self.stop - self.start) / self.step + 1e-9) + 1
            return [_tidy(self.start + i * self.step) for i in range(n)]
        n = self.num or 2
        if self.spacing == "log":
            a, b = math.log(self.start), math.log(self.stop)
            return [_tidy(math.exp(a + (b - a) * i / (n - 1))) for i in range(n)]
        return [_tidy(self.start + (self.stop - self.start) * i / (n - 1)) for i in range(n)]


class SampleRange(StrictModel):
    """A continuous sample axis: values between ``low`` and ``high``."""

    low: float = Field(allow_inf_nan=False)
    high: float = Field(allow_inf_nan=False)
    spacing: Spacing = "linear"
    integer: bool = Field(default=False, description="round down to whole numbers (each equally likely)")

    @model_validator(mode="after")
    def _ordered(self) -> SampleRange:
        if not self.low < self.high:
            raise ValueError(f"low = {self.low} is not below high = {self.high}; allowed: low < high")
        if self.spacing == "log" and self.low <= 0:
            raise ValueError(f"spacing 'log' from low = {self.low}; allowed: low > 0")
        if self.integer and math.ceil(self.low) > math.floor(self.high):
            raise ValueError(f"integer: true from low = {self.low:g} to high = {self.high:g}, which holds no whole "
                             "number; allowed: low and high with at least one whole number between them (ends included)")
        return self

    def value(self, u: float) -> float:
        if self.integer:
            lo, hi = math.ceil(self.low), math.floor(self.high)
            return float(min(hi, lo + math.floor(u * (hi - lo + 1))))
        if self.spacing == "log":
            a, b = math.log(self.low), math.log(self.high)
            return _tidy(math.exp(a + (b - a) * u))
        return _tidy(self.low + (self.high - self.low) * u)




class SampleDesign(StrictModel):
    """A Latin hypercube or Sobol sample (``scipy.stats.qmc``) of ``size`` points over its axes."""

    method: Literal["latin_hypercube", "sobol"]
    size: int = Field(ge=1, le=MAX_RUNS, description="number of sample points")
    seed: int = Field(default=0, ge=0, description="seed of the (scrambled) design: same seed, same points")
    axes: dict[str, Any] = Field(min_length=1, description="axis key -> {low, high[, spacing, integer]} or a list of choices")

    @field_validator("size")
    @classmethod
    def _power_of_two(cls, size: int, info: ValidationInfo) -> int:
        if info.data.get("method") == "sobol" and size & (size - 1):
            raise ValueError(f"allowed with method 'sobol': a power of 2 (keeps the Sobol sequence balanced), "
                             f"e.g. {1 << max(0, size.bit_length() - 1)} or {1 << size.bit_length()}")
        return size

    def unit_points(self) -> list[list[float]]:
        from scipy.stats import qmc

        d = len(self.axes)
        if self.method == "sobol":
            pts = qmc.Sobol(d, scramble=True, seed=self.seed).random_base2(int(math.log2(self.size)))
        else:
            pts = qmc.LatinHypercube(d, seed=self.seed).random(self.size)
        return pts.tolist()


def parse_axis(value: Any, model: type[StrictModel], key: str, where: str) -> Any:
    """A list (kept), or a mapping validated as ``model`` (a range); one message naming the axis."""
    if isinstance(value, list):
        if not value:
            raise UserInputError(f"{where}: key '{key}' is an empty list; allowed: at least one value")
        return value
    if not isinstance(value, dict):
        raise UserInputError(f"{where}: key '{key}' has value {_short(value)}; allowed: a list of values or a "
                             f"mapping with keys {', '.join(model.model_fields)}")
    try:
        axis = model.model_validate(value)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        sub = ".".join(str(p) for p in err.get("loc", ()))
        full = key + (f".{sub}" if sub else "")
        if err.get("type") == "extra_forbidden":
            raise UserInputError(f"{where}: unknown key '{full}'. allowed keys here: "
                                 f"{', '.join(model.model_fields)}") from None
        if err.get("type") == "missing":
            raise UserInputError(f"{where}: key '{key}' has no '{sub}'; allowed: a mapping with keys "
                                 f"{', '.join(model.model_fields)}") from None
        msg = str(err.get("msg", "invalid value")).removeprefix("Value error, ")
        if "allowed" not in msg:  # pydantic's own text (a type, a bound) names no alternative
            msg = f"{msg}; allowed: a mapping with keys {', '.join(model.model_fields)} of valid values"
        raise UserInputError(f"{where}: key '{full}' has value {_short(err.get('input'))}; {msg}") from None
    return axis.values() if isinstance(axis, RangeAxis) else axis


def combination_count(grid_axes: dict[str, list], sample: SampleDesign | None) -> int:
    """How many combinations the axes give: the product of the grid axes' sizes times the sample
    size (computed from the sizes alone, so a too large sweep is refused before any is made)."""
    count = math.prod(len(values) for values in grid_axes.values())
    return count * (sample.size if sample is not None else 1)


def iter_combinations(grid_axes: dict[str, list], sample: SampleDesign | None,
                      sample_axes: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Every combination, grid first (its first axis slowest), each grid point crossed with every
    sample point; one at a time (the sample's unit points are drawn once)."""
    points: list[dict[str, Any]] = [{}]
    if sample is not None:
        keys = list(sample_axes)
        points = []
        for u in sample.unit_points():
            point = {}
            for key, x in zip(keys, u):
                axis = sample_axes[key]
                point[key] = axis[min(len(axis) - 1, int(x * len(axis)))] if isinstance(axis, list) else axis.value(x)
            points.append(point)
    for combo in itertools.product(*grid_axes.values()):
        grid = dict(zip(grid_axes, combo))
        for point in points:
            yield {**grid, **point}


def _short(value: Any, limit: int = 60) -> str:
    """A value for a message: numbers as %g, lists and mappings as JSON, cut at ``limit`` characters."""
    import json

    text = json.dumps(value, separators=(",", ":")) if isinstance(value, (dict, list)) else (
        f"{value:g}" if isinstance(value, float) else str(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _tidy(x: float) -> float:
    """12 significant digits: 0.1 * 3 is 0.3 in the table and in the run's hash."""
    return float(f"{x:.12g}")
