"""Benchmark: the time ``report.html`` adds to a run (target under 2 s).

Runs a scenario once in-process (default the reference scenario, ``scenarios/wzl_500rpm_nuh.yaml``:
3 h, plots on) into a temporary folder, then times
:func:`ballscrew_cosim.results.report.write_report` on that folder in this process, where a run has
already imported pandas and matplotlib (``report_s``: best and median of ``--repeats``), and once in
a fresh process, imports included (``report_fresh_process_s``).

Prints, last, one JSON line: {"scenario", "timeseries_rows", "page_bytes", "report_s",
"report_median_s", "report_fresh_process_s", "target_s"}.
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
        run_scenario(scenario, folder, backend="inprocess", progress=False)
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
                  "report_fresh_process_s": round(fresh, 3), "target_s": TARGET_S}
    print(f"report.html of {scenario.name}: {result['report_s']} s (best of {args.repeats}), "
          f"{result['report_fresh_process_s']} s in a fresh process; {result['page_bytes']} bytes")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
