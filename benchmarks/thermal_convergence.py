"""Mesh convergence of the thermal model: default mesh vs the mesh refined uniformly once.

Runs the 500 rpm pendulum for 3 h with calibrated parameters on both meshes and prints, per virtual
sensor, the final temperatures and their difference. Criterion: no sensor changes by more than
0.05 K. The LAST line is JSON: {"nodes", "nodes_refined", "max_change_K", "sensor", "passed"}.

Usage: python benchmarks/thermal_convergence.py [--rpm 500] [--duration-s 10800] [--refinement 2]
"""
from __future__ import annotations

import argparse
import json

from thermal_3h import run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rpm", type=float, default=500.0)
    ap.add_argument("--duration-s", type=float, default=10800.0)
    ap.add_argument("--refinement", type=int, default=2)
    args = ap.parse_args()
    coarse, log_c, *_ = run(args.rpm, args.duration_s, 1)
    fine, log_f, *_ = run(args.rpm, args.duration_s, args.refinement)
    worst, name = 0.0, ""
    for k in range(1, 19):
        col = f"T{k}"
        tc, tf = log_c[col].iloc[-1], log_f[col].iloc[-1]
        print(f"{col:4s} default {tc - 273.15:8.3f} degC  refined {tf - 273.15:8.3f} degC  change {tf - tc:+.4f} K")
        if abs(tf - tc) > worst:
            worst, name = abs(tf - tc), col
    print(json.dumps({"nodes": coarse.network.n_nodes, "nodes_refined": fine.network.n_nodes,
                      "max_change_K": round(float(worst), 4), "sensor": name, "passed": bool(worst <= 0.05)}))


if __name__ == "__main__":
    main()
