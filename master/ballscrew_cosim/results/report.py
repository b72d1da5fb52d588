"""``report.html``: one self-contained page of a run folder, for engineers who look rather than read.

It reads the folder's files only (``summary.json``, ``timeseries.csv``, ``exchanges.csv``,
``scenario.resolved.yaml``, ``plots/*.png``): warnings in a box at the top, the scenario in words
(:mod:`.report_words`), the load cases, sensors over time, the temperature along the axis,
displacement against load cold and warm (with the band when the summary has one), the final
sensors and heat flows, the energy balance and the wall time. Figures drawn here are inline SVG,
the run's PNGs inline base64; the page loads nothing (:mod:`.html`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from . import figures
from .html import esc, figure_image, page, png_file_image, table, write_page
from .inputs import SUMMARY, load_case_label, read_summary
from .report_words import scenario_rows, versions_rows

REPORT = "report.html"
AXIS_PLOT, SENSORS_PLOT, DISPLACEMENT_PLOT = "temperature_along_axis.png", "sensors.png", "displacement_vs_load.png"
SHOWN_IN_SECTIONS = (SENSORS_PLOT, DISPLACEMENT_PLOT, AXIS_PLOT)
"""The run's PNGs shown in their own sections; the others go under "More figures". A run with
plots has drawn them already, so the report embeds them; if they are missing it draws sensors and
displacement itself (from timeseries.csv and summary.json). A run with ``outputs.plots: false``
gets no figures at all (:func:`draws_figures`)."""


def draws_figures(resolved: dict[str, Any]) -> bool:
    """Whether the page of a run shows figures: not for a scenario with ``outputs.plots: false``
    (its ``scenario.resolved.yaml``). Drawing the three figures of the page costs about 3 s, half of
    a short run; a user who asked for no plots asked for none here either. A folder without a
    resolved scenario (made by hand) gets them."""
    outputs = resolved.get("outputs")
    return not (isinstance(outputs, dict) and outputs.get("plots") is False)


def number_text(key: str, value: float) -> str:
    """How a number is shown: 4 decimals for um, 1 for N, 3 for degC, W and Nm, else 6 significant digits."""
    if not math.isfinite(value):
        return str(value)
    for suffix, digits in (("_um", 4), ("_N", 1), ("_degC", 3), ("_W", 3), ("_Nm", 4), ("_s", 2)):
        if key.split("[")[0].endswith(suffix) or f"{suffix}_" in key:
            return f"{value:.{digits}f}"
    return f"{value:.6g}"


def _num(key: str, value: Any) -> Any:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (number_text(key, float(value)), value)
    return value


def _load(folder: Path) -> dict[str, Any]:
    import pandas as pd
    import yaml

    data: dict[str, Any] = {"summary": read_summary(folder / SUMMARY, "results folder")}
    for name in ("timeseries", "exchanges"):
        p = folder / f"{name}.csv"
        data[name] = pd.read_csv(p) if p.is_file() else None
    p = folder / "scenario.resolved.yaml"
    data["resolved"] = (yaml.safe_load(p.read_text(encoding="utf-8")) or {}) if p.is_file() else {}
    return data


def _warnings_box(summary: dict[str, Any]) -> str:
    warnings = [str(w) for w in summary.get("warnings", [])]
    if not warnings:
        return '<div class="box ok" id="warnings">No warnings.</div>'
    items = "".join(f"<li>{esc(w)}</li>" for w in warnings)
    return f'<div class="box" id="warnings"><strong>{len(warnings)} warning(s)</strong><ul>{items}</ul></div>'


def _case_cells(case: dict[str, Any]) -> dict[str, Any]:
    """A load case's values by row name: lists (bands) split into ``[0]``, ``[1]``, mappings (the
    band's sigma parts) into ``.<part>``."""
    out: dict[str, Any] = {}
    for k, v in case.items():
        if isinstance(v, list):
            out.update({f"{k}[{i}]": x for i, x in enumerate(v)})
        elif isinstance(v, dict):
            out.update({f"{k}.{part}": x for part, x in v.items()})
        else:
            out[k] = v
    return out


def load_case_table(summary: dict[str, Any]) -> str:
    """Quantities as rows, load cases as columns (:func:`_case_cells`)."""
    cases = [_case_cells(c) for c in summary.get("load_cases", [])]
    keys: list[str] = []
    for case in cases:
        keys.extend(k for k in case if k not in keys)
    rows = []
    for key in keys:
        base = key.partition("[")[0].partition(".")[0]
        rows.append([key] + [_num(base, case.get(key)) for case in cases])
    head = ["quantity"] + [load_case_label(float(c.get("axial_load_N", math.nan))) for c in cases]
    return table(head, rows, "load-cases")


def mapping_table(values: dict[str, Any], cls: str, unit_key: str = "") -> str:
    """A two-column table of a flat mapping (sensors, heat flows); ``unit_key`` decides the number format."""
    return table(("name", "value"), [[k, _num(unit_key or k, v)] for k, v in values.items()], cls)


NO_FIGURES = ('<p class="muted" id="no-figures">No figures: this run was set to draw none '
              "(<code>outputs.plots: false</code>); with <code>outputs.plots: true</code> the page shows "
              "displacement against load, the sensors over time, the temperature along the axis and the "
              "energy balance.</p>")


def _run_plot_or(folder: Path, name: str, alt: str, draw) -> str:
    """The run's ``plots/<name>`` inline if it is there, else what ``draw()`` returns (``draw`` is
    None: nothing, :func:`draws_figures`)."""
    png = folder / "plots" / name
    if png.is_file():
        return png_file_image(png, alt)
    return draw() if draw is not None else ""


def _axis_section(folder: Path) -> str:
    png = folder / "plots" / AXIS_PLOT
    if png.is_file():
        return png_file_image(png, "temperature along the axis at the end of the run")
    return ('<p class="muted" id="no-axis-plot">The temperature along the axis needs the FMUs\' node temperatures, '
            "which a run folder keeps only as the plot <code>plots/temperature_along_axis.png</code>; this run "
            "wrote no plots (<code>outputs.plots: false</code>).</p>")


def _more_figures(folder: Path) -> list[str]:
    pngs = [p for p in sorted((folder / "plots").glob("*.png")) if p.name not in SHOWN_IN_SECTIONS]
    return ["<h2>More figures</h2>"] + [png_file_image(p, p.stem.replace("_", " ")) for p in pngs] if pngs else []


def _energy_rows(summary: dict[str, Any], ts) -> list[list[Any]]:
    rows = [[k, _num(k, summary[k])] for k in ("energy_balance_error", "stored_energy_J") if k in summary]
    if ts is not None and len(ts) and {"heat_in_J", "heat_out_J"} <= set(ts.columns):
        last = ts.iloc[-1]
        rows += [["heat_in_J (end)", _num("heat_in_J", float(last["heat_in_J"]))],
                 ["heat_out_J (end)", _num("heat_out_J", float(last["heat_out_J"]))]]
    return rows


def _nut_positions_text(summary: dict[str, Any]) -> str:
    pos = summary.get("load_case_nut_positions_m") or {}
    where = " and ".join(f"{pos[k] * 1000:.1f} mm ({k})" for k in ("cold", "warm")
                         if isinstance(pos.get(k), (int, float)))
    sensor = summary.get("displacement_sensor")
    return (f"<p>Test nut at {esc(where or 'an unknown position')}. Displacement: the test nut relative to the "
            "thread next to it; sensor: what the rig's displacement sensor reads"
            + (f" (mounted on the {esc(sensor)})" if sensor else "") + ".</p>")


def report_body(folder: Path, data: dict[str, Any]) -> str:
    summary, ts = data["summary"], data["timeseries"]
    name = summary.get("scenario") or data["resolved"].get("name") or folder.name
    draw = draws_figures(data["resolved"])
    parts = [f"<h1>{esc(name)}</h1>", f"<p>{esc(data['resolved'].get('description', ''))}</p>",
             _warnings_box(summary), "" if draw else NO_FIGURES,
             "<h2>Scenario</h2>", table(("what", "setting"), scenario_rows(data["resolved"], summary), "scenario"),
             "<h2>Load cases</h2>",
             _nut_positions_text(summary),
             load_case_table(summary),
             _run_plot_or(folder, DISPLACEMENT_PLOT, "displacement against load, cold and warm",
                          (lambda: (figure_image(figures.displacement_figure(summary),
                                                 "displacement against load, cold and warm")
                                    if summary.get("load_cases") else "")) if draw else None)]
    parts += ["<h2>Sensors over time</h2>",
              _run_plot_or(folder, SENSORS_PLOT, "sensor temperatures over time",
                           (lambda: (figure_image(figures.sensors_figure(ts), "sensor temperatures over time")
                                     if ts is not None else "<p>no timeseries.csv</p>")) if draw else None),
              "<h3>Final sensors [degC]</h3>", mapping_table(summary.get("sensors_degC") or {}, "sensors", "_degC"),
              "<h2>Temperature along the axis</h2>", _axis_section(folder),
              "<h2>Heat flows of the last increment [W]</h2>", mapping_table(summary.get("heat_flows_W") or {}, "heat-flows", "_W"),
              "<h2>Energy balance</h2>", table(("quantity", "value"), _energy_rows(summary, ts), "energy")]
    if draw and ts is not None and {"stored_energy_J", "heat_in_J", "heat_out_J", "energy_balance_rel"} <= set(ts.columns):
        parts.append(figure_image(figures.energy_figure(ts), "energy balance over time"))
    friction = dict(summary.get("nut_friction_torque_Nm") or {})
    parts += ["<h2>Nut friction torque</h2>", mapping_table(friction, "friction", "_Nm"),
              "<h2>Run</h2>", table(("quantity", "value"), [["wall_time_s", _num("wall_time_s", summary.get("wall_time_s", math.nan))],
                                                          ["mechanical_solves", _num("n", summary.get("mechanical_solves", math.nan))]], "run"),
              "<h3>Versions</h3>", table(("package", "version"), versions_rows(data["resolved"]), "versions")]
    return "\n".join(parts + _more_figures(folder))


def write_report(folder: Path | str) -> Path:
    """Write ``report.html`` into the run folder ``folder`` (replacing one that is there).

    Raises
    ------
    UserInputError
        ``folder`` is not a run folder (no readable ``summary.json``).
    """
    folder = Path(folder)
    data = _load(folder)
    title = f"ballscrew report: {data['summary'].get('scenario', folder.name)}"
    return write_page(folder / REPORT, page(title, report_body(folder, data)))
