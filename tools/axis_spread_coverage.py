#!/usr/bin/env python3
"""How well the axis spread covers the true axis error, from sweeps run with --save-first.

    elbowcal sweep scenarios/sweeps/loose_mount.yaml --out out/loose_mount --save-first 1000
    tools/axis_spread_coverage.py out/loose_mount [more sweep directories]

Per sweep, over its identifiable trials with a saved result.json: the ratio of the larger axis
error (trials.csv, against the simulator's truth) to the larger of the three spreads
(result.json's axis_spread_deg), its median, 90th percentile and maximum, and how many trials
have a spread above 2.5, 3 and 4 deg.
"""
import csv
import json
import os
import sys


def coverage(directory):
    with open(os.path.join(directory, "trials.csv")) as f:
        rows = list(csv.DictReader(f))
    ratios, spreads = [], []
    for r in rows:
        path = os.path.join(directory, "trials", f"{int(r['trial']):04d}", "result.json")
        if float(r["identifiable"]) <= 0 or not os.path.exists(path):
            continue
        with open(path) as f:
            s = json.load(f)["axis_spread_deg"]
        spread = max(s["time"], s["fe"], s["ps"])
        error = max(float(r["axis1_err_deg"]), float(r["axis2_err_deg"]))
        ratios.append(error / max(spread, 1e-9))
        spreads.append(spread)
    return sorted(ratios), spreads


def main(directories):
    for d in directories:
        ratios, spreads = coverage(d)
        n = len(ratios)
        if n == 0:
            print(f"{d}: no identifiable trials with a saved result.json")
            continue
        q = lambda p: ratios[min(n - 1, int(p * n))]
        above = ", ".join(f">{x}: {sum(s > x for s in spreads)}" for x in (2.5, 3, 4))
        print(f"{d}: {n} trials, error / spread median {q(0.5):.2f}, 90th percentile "
              f"{q(0.9):.2f}, max {ratios[-1]:.2f}; spread {above}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
