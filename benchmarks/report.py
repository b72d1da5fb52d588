"""Benchmark: the time ``report.html`` adds to a run (target under 2 s).

Every run writes ``report.html`` into its folder before the folder's atomic rename
(:meth:`ballscrew_cosim.results.run_result.RunResult.write_files`), so the time it adds to a run
is the time of :func:`ballscrew_cosim.results.report.write_report` on the run's files. This runs a
scenario once in-process (default the reference scenario, ``scenarios/wzl_500rpm_nuh.yaml``: 3 h,
plots on) into a temporary folder without the report (``report=False``), then times
``write_report`` on that folder in this process, where the run has already imported pandas and
matplotlib, as in a run (``report_s``: best and median of ``--repeats``), and once in a fresh
process, imports included (``report_fresh_process_s``); ``run_wall_s`` is the run's own wall time
(summary.json) for scale.

Prints, last, one JSON line: {"scenario", "timeseries_rows", "page_bytes", "report_s",
"report_median_s", "report_fresh_process_s", "run_wall_s", "target_s"}.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 2.0


def main() -> None:
    from ballscrew_cosim.results.report import write_report
    from ballscrew_cosim.run import run_scenario
    from ballscrew_cosim.scenario import load_scenario

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "wzl_500rpm_nuh.yaml"))
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="ballscrew_bench_report_") as tmp:
        folder = Path(tmp) / "run"
        scenario = load_scenario(args.scenario)
        print(f"running {scenario.name} in-process ...", file=sys.stderr)
        summary = run_scenario(scenario, folder, backend="inprocess", progress=False, report=False)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            page = write_report(folder)
            times.append(time.perf_counter() - t0)
        code = ("import time, sys; t0 = time.perf_counter(); from ballscrew_cosim.results.report import write_report; "
                f"write_report({str(folder)!r}); print(time.perf_counter() - t0)")
        fresh = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
        rows = sum(1 for _ in (folder / "timeseries.csv").open()) - 1
        result = {"scenario": scenario.name, "timeseries_rows": rows, "page_bytes": page.stat().st_size,
                  "report_s": round(min(times), 3), "report_median_s": round(statistics.median(times), 3),
                  "report_fresh_process_s": round(fresh, 3), "run_wall_s": round(summary["wall_time_s"], 3),
                  "target_s": TARGET_S}
    print(f"report.html of {scenario.name}: {result['report_s']} s (best of {args.repeats}), "
          f"{result['report_fresh_process_s']} s in a fresh process; {result['page_bytes']} bytes")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
