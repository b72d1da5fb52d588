"""The scenario of a run in words, from its ``scenario.resolved.yaml`` (and ``summary.json``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any


def _get(d: dict[str, Any], *path: str, default: Any = None) -> Any:
    for key in path:
        if not isinstance(d, dict) or key not in d:
            return default
        d = d[key]
    return d


def rig_words(resolved: dict[str, Any]) -> str:
    rig = resolved.get("rig")
    if not rig:
        return "not recorded"
    text = Path(str(rig)).stem
    overlay = resolved.get("rig_overlay")
    return text + (f", with the values of {Path(str(overlay)).name}" if overlay else "")


def cycle_words(resolved: dict[str, Any]) -> str:
    oc = resolved.get("operating_cycle") or {}
    if not oc:
        return "not recorded"
    duration = float(resolved.get("duration_s", 0.0))
    start = oc.get("start_position_mm")
    text = (f"pendulum travel of {oc.get('travel_length_mm', '?'):g} mm at up to {oc.get('max_speed_rpm', '?'):g} rpm "
            f"(acceleration {oc.get('acceleration_rpm_s', '?'):g} rpm/s, dwell {oc.get('dwell_s', '?'):g} s)"
            + (f" from {float(start):.1f} mm" if start is not None else "")
            + f", for {duration:g} s ({duration / 3600.0:.2f} h)")
    amb, init = resolved.get("ambient_degC"), resolved.get("initial_temperature_degC")
    if amb is not None:
        text += f"; ambient {amb:g} degC" + (f", start at {init:g} degC" if init is not None else "")
    return text


def algorithm_words(resolved: dict[str, Any], summary: dict[str, Any]) -> str:
    method = _get(resolved, "coupling", "method", default=summary.get("coupling", "?"))
    words = {"nuh": "NUH (one exchange: the thermal run first, then the mechanical load cases)",
             "uh": "UH (fixed exchange steps)",
             "iterative": "iterative (each exchange repeated from saved states until it converges)",
             "adaptive": "adaptive (error-controlled exchange steps)"}.get(str(method), str(method))
    steps = summary.get("exchange_steps")
    if steps and method != "nuh":
        words += f", {steps} exchange step(s)"
    if method == "iterative":
        it = _get(resolved, "coupling", "iteration", default={}) or {}
        words += (f"; tolerances {it.get('torque_tolerance_Nm')} Nm, {it.get('temperature_tolerance_K')} K, "
                  f"at most {it.get('max_iterations')} iterations")
    if method == "adaptive":
        ad = _get(resolved, "coupling", "adaptive", default={}) or {}
        words += (f"; tolerances {ad.get('displacement_tolerance_um')} um, {ad.get('preload_tolerance_N')} N, "
                  f"{ad.get('temperature_tolerance_K')} K")
    return words


def friction_words(resolved: dict[str, Any]) -> str:
    fr = resolved.get("friction") or {}
    if not fr:
        return "not recorded"
    return (f"nut friction from {fr.get('source')} ({fr.get('parameters')} parameters), load case "
            f"{fr.get('load_case')}, scaling {fr.get('scaling')}")


def scenario_rows(resolved: dict[str, Any], summary: dict[str, Any]) -> list[list[str]]:
    """(what, setting) rows: rig, cycle, algorithm, friction, mapping, thermal, mechanics, backend."""
    mapping = resolved.get("mapping") or {}
    thermal = resolved.get("thermal") or {}
    mech = resolved.get("mechanics") or {}
    backend = summary.get("backend", "?")
    if summary.get("fmi_version"):
        backend += f", FMI {summary['fmi_version']}"
    return [
        ["rig", rig_words(resolved)],
        ["cycle", cycle_words(resolved)],
        ["algorithm", algorithm_words(resolved, summary)],
        ["friction", friction_words(resolved)],
        ["mapping", f"{mapping.get('method', '?')} (at least {mapping.get('minimum_nodes', '?')} nodes)"
         if mapping else "not recorded"],
        ["thermal", f"time increment {thermal.get('time_increment_s', '?')} s, {thermal.get('parameters', '?')} "
         "parameters" if thermal else "not recorded"],
        ["mechanics", f"{mech.get('load_job', '?')}, {mech.get('load_steps', '?')} load steps" if mech else "not recorded"],
        ["backend", backend],
    ]


def versions_rows(resolved: dict[str, Any]) -> list[list[str]]:
    versions = resolved.get("versions") or {}
    return [[k, str(v)] for k, v in versions.items()] or [["versions", "not recorded"]]
