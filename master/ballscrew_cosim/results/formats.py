"""A comparison as a text table (stdout) and as JSON."""
from __future__ import annotations

import json
import math
from typing import Any

from .compare import Comparison, QuantityResult

STATUS = {True: "ok", False: "FAIL"}


def cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "" if value is None else str(value)


def tolerance_text(r: QuantityResult) -> str:
    """The tolerance in words: ``<= 0.01`` for a number, ``+/- 2 s, +/- 0.01`` for a series."""
    if r.tolerance is None:
        return "equal"
    if r.kind == "series":
        return f"+/- {r.tolerance.time_s:g} s, +/- {r.allowed:.3g}"
    return f"<= {r.allowed:.3g}"


def format_table(cmp: Comparison, everything: bool = True) -> str:
    """One row per quantity (``everything=False``: the failures only) and a last line with the counts."""
    rows = [r for r in cmp.results if everything or not r.passed]
    head = ("status", "quantity", "reference", "candidate", "difference", "tolerance")
    body = [(STATUS[r.passed], r.key, cell(r.reference), cell(r.candidate), cell(r.difference), tolerance_text(r))
            for r in rows]
    widths = [max([len(h)] + [len(b[i]) for b in body]) for i, h in enumerate(head)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(line, widths)).rstrip() for line in [head, *body]]
    for r in rows:
        if not r.passed and r.kind == "series":
            lines.append(f"  {r.key}: {r.message}")
    lines.extend(f"note: {n}" for n in cmp.notes)
    n_fail = len(cmp.failures)
    lines.append(f"{len(cmp.results)} quantities, {len(cmp.results) - n_fail} inside the tolerances, {n_fail} outside"
                 f" (reference {cmp.reference}, candidate {cmp.candidate})")
    return "\n".join(lines)


def _json_number(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)   # JSON has no NaN / inf
    return v


def to_dict(cmp: Comparison) -> dict[str, Any]:
    """The comparison as plain data (what ``--json FILE`` writes)."""
    items = []
    for r in cmp.results:
        item = {"key": r.key, "kind": r.kind, "passed": r.passed, "reference": _json_number(r.reference),
                "candidate": _json_number(r.candidate), "difference": _json_number(r.difference),
                "allowed": _json_number(r.allowed), "message": r.message}
        if r.tolerance is not None:
            item["tolerance"] = r.tolerance.model_dump()
        if r.tube is not None:
            item["points_outside"] = int(r.tube.outside.sum())
            item["first_outside_s"] = r.tube.first_outside_s
        items.append(item)
    return {"reference": str(cmp.reference), "candidate": str(cmp.candidate), "scenario": cmp.scenario,
            "passed": cmp.passed, "quantities": len(cmp.results), "failures": len(cmp.failures),
            "notes": cmp.notes, "results": items}


def to_json(cmp: Comparison) -> str:
    return json.dumps(to_dict(cmp), indent=2)
