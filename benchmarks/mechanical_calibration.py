"""Mechanical calibration stage: 4 rig values (preload, contact angle, groove conformity,
spacer stiffness) fitted to the 6-point twin cold load test of ``scenarios/calibration_mechanical.yaml``
by multi-start bounded least squares, one core. ``wall_s`` covers reading the file, the range check,
every start, the Jacobian at the optimum and the outputs (overlay, table, plot); ``evaluations``
counts model load curves (one MechanicalModel build + one cold solve per load point). The last
stdout line is one JSON object.

    python benchmarks/mechanical_calibration.py [CALIBRATION.yaml]
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

from ballscrew_cosim.blas_threads import BLAS_THREAD_VARIABLES  # noqa: E402 - no NumPy in it

for _var in BLAS_THREAD_VARIABLES:
    os.environ.setdefault(_var, "1")

from ballscrew_cosim.calibration.mechanical.calibrate import calibrate_mechanical_from_file

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "calibration_mechanical.yaml"
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        r = calibrate_mechanical_from_file(path, out_dir=Path(out))
        wall = time.perf_counter() - t0
    print(json.dumps({
        "benchmark": "mechanical_calibration", "parameters": len(r["parameters"]),
        "load_points": r["load_points"],
        "wall_s": round(wall, 2), "evaluations": r["evaluations"], "cost_final": r["cost_final"],
        "rms_residual_um": r["rms_residual_um"], "starts": len(r["starts"]),
        "calibrated": {k: float(f"{v:.6g}") for k, v in r["calibrated_values"].items()},
        "standard_errors": {k: float(f"{v:.4g}") for k, v in r["standard_errors"].items()},
        "start_status": [s["status"] for s in r["starts"]],
        "singular_values_um_per_100pct": [float(f"{v:.4g}") for v in r["singular_values_um_per_100pct"]],
        "condition_number": float(f"{r['condition_number']:.4g}"),
        "not_separable": [[p["a"], p["b"], round(p["correlation"], 3)] for p in r["not_separable"]],
    }))


if __name__ == "__main__":
    main()
