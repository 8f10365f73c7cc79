#!/usr/bin/env python3
"""The hinge model on the RepoIMU pendulum of ../shared/realdata/pendulum.

Each pair of neighbouring segments (1-2, 2-3) is calibrated with `elbowcal calibrate SEG_A SEG_B
--format repoimu --drop-glitches --fusion 6d|9d` (the default joint model, auto), and its hinge
angle compared with the optical reference: the relative Vicon rotation of the two segments, its
twist about the hinge axis that the Vicon rotations themselves show (the first principal direction
of the rotation vectors since the first sample). Rows whose Vicon quaternion is not a unit one,
and reference samples more than 10 deg from the median of their 11 neighbours (marker glitches),
carry no reference. Prints one table: verdict, joint model, stated axis spread, hinge angle error
std at the better sign (and 1.4826 times its median absolute deviation, which the reference's
remaining glitches and the estimate's worst moments leave out), the stated angle uncertainty, the
gyro runs at their range that elbowcal reports (gyro_saturation) and the error std away from
them (each run and the 2 s after it left out; --after-saturation S), and the reference's own
range.

--check: exit 1 unless pair 1-2 is answered as a hinge within 2 deg error std from both sources,
and a pair whose gyro clips states an angle uncertainty of at least half its error std and, as a
hinge, is within 2 deg error std away from the clipped runs (the fusion's lost rotation taken
back: 1.28 deg; 2.58 with the forward pass alone).
Exit 77 (skip) where DIR/pendulum does not exist.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAME = "Pendulum_Test02a_Trial1_Segment_%d.csv"
AFTER_SATURATION_S = 2.0  # left out after a gyro run at its range (the filter's tau_acc 2 s)
MAX_ERROR_TO_STATED = 2.0  # --check: a pair with clipped runs, its error std over the stated
MAX_AWAY_ERROR_DEG = 2.0  # --check: a hinge with clipped runs, its error std away from them


def load(path):
    rows = []
    with open(path) as f:
        lines = f.read().splitlines()[2:]
    for ln in lines:
        fields = ln.split(";")[:5]
        row = []
        for x in fields:
            try:
                row.append(float(x))
            except ValueError:
                row.append(np.nan)
        rows.append(row)
    return np.array(rows)


def qmul(a, b):
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], 1)


def conj(q):
    return q * np.array([1, -1, -1, -1])


def reference(path_a, path_b):
    """t, the optical hinge angle [deg] (NaN without reference), the rows kept as elbowcal keeps
    them (repeated time stamps dropped)."""
    a, b = load(path_a), load(path_b)
    keep = np.r_[True, np.diff(a[:, 0]) > 0]
    a, b = a[keep], b[keep]
    qa, qb = a[:, 1:5], b[:, 1:5]
    na, nb = np.linalg.norm(qa, axis=1), np.linalg.norm(qb, axis=1)
    ok = (np.abs(na - 1) < 0.01) & (np.abs(nb - 1) < 0.01)
    qa, qb = qa / na[:, None], qb / nb[:, None]
    rel = qmul(conj(qa), qb)
    k0 = np.where(ok)[0][0]
    d = qmul(conj(np.repeat(rel[k0:k0 + 1], len(rel), 0)), rel)
    d[d[:, 0] < 0] *= -1
    v = d[:, 1:4]
    angle = 2 * np.arctan2(np.linalg.norm(v, axis=1), d[:, 0])
    rv = v / np.maximum(np.linalg.norm(v, axis=1), 1e-12)[:, None] * angle[:, None]
    sel = ok & (angle < np.radians(120))
    axis = np.linalg.svd(rv[sel], full_matrices=False)[2][0]
    th = np.degrees(2 * np.arctan2(v @ axis, d[:, 0]))
    th[~ok] = np.nan
    pad = np.pad(th, 5, mode="edge")
    med = np.nanmedian(np.lib.stride_tricks.sliding_window_view(pad, 11), axis=1)
    th[np.abs(th - med) > 10] = np.nan
    return a[:, 0], th


def error_std(angles_csv, t_ref, ref, robust=False, leave_out=()):
    """leave_out: (t0, t1) spans whose samples are not counted"""
    with open(angles_csv) as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    fe = np.array([float(r["fe_deg"]) if r["fe_deg"] else np.nan for r in rows])
    m = np.interp(t, t_ref, ref)
    for t0, t1 in leave_out:
        m[(t >= t0) & (t <= t1)] = np.nan
    best = np.inf
    for sign in (1, -1):
        e = sign * fe - m
        e = e[~np.isnan(e)]
        if robust:  # 1.4826 times the median absolute deviation: the std that outliers leave
            best = min(best, 1.4826 * float(np.median(np.abs(e - np.median(e)))))
        else:
            best = min(best, float(np.std(e)))
    return best


def online(args, folder):
    """--online: one row per pair and source."""
    print("| pair | source | at the end | ready rows | held rows | hinge angle error std over "
          "the ready rows [deg] | time [s] |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as work:
        for i, j in ((1, 2), (2, 3)):
            pa, pb = os.path.join(folder, NAME % i), os.path.join(folder, NAME % j)
            t_ref, ref = reference(pa, pb)
            for source in ("6d", "9d"):
                out = os.path.join(work, f"{i}{j}{source}.json")
                ang = os.path.join(work, f"{i}{j}{source}.csv")
                t0 = time.monotonic()
                run = subprocess.run([args.elbowcal, "calibrate", pa, pb, "--format", "repoimu",
                                      "--drop-glitches", "--fusion", source, "--online",
                                      "--joint", "hinge", "--out", out, "--angles", ang],
                                     capture_output=True, text=True)
                seconds = time.monotonic() - t0
                if run.returncode != 0:
                    reason = run.stderr.strip().splitlines()[-1] if run.stderr else "?"
                    reason = reason[reason.find("(") + 1:][:70] if "(" in reason else reason[:70]
                    print(f"| seg{i}-seg{j} | {source} | not ready: {reason} | - | - | - | "
                          f"{seconds:.2f} |")
                    continue
                with open(ang) as f:
                    rows = list(csv.DictReader(f))
                ready = np.mean([r["ready"] == "1" for r in rows])
                held = np.mean([r.get("axes_held") == "1" for r in rows])
                err = error_std(ang, t_ref, ref)
                print(f"| seg{i}-seg{j} | {source} | ready | {100 * ready:.0f} % | "
                      f"{100 * held:.0f} % | {err:.2f} | {seconds:.2f} |")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default=os.path.join(os.path.dirname(REPO), "shared", "realdata"))
    p.add_argument("--elbowcal", default=os.path.join(REPO, "build", "apps", "elbowcal"))
    p.add_argument("--check", action="store_true")
    p.add_argument("--after-saturation", type=float, default=AFTER_SATURATION_S,
                   help="seconds left out after each clipped gyro run in the 'std away from it' "
                        "column (default %(default)s)")
    p.add_argument("--online", action="store_true",
                   help="the online calibrator instead (calibrate --online --joint hinge): its "
                        "ready rows' share and their hinge angle's error std")
    p.add_argument("--skip-code", type=int, default=0)
    args = p.parse_args()
    folder = os.path.join(args.data, "pendulum")
    if not os.path.isdir(folder):
        print(f"skipped: no {folder}")
        return args.skip_code
    if args.online:
        return online(args, folder)
    failures = []
    print("| pair | source | verdict | joint model | stated axis SE [deg] | hinge angle error std "
          "[deg] | stated angle uncertainty [deg] | robust std [deg] | gyro saturated | std away "
          "from it [deg] | reference range [deg] | time [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as work:
        for i, j in ((1, 2), (2, 3)):
            pa, pb = os.path.join(folder, NAME % i), os.path.join(folder, NAME % j)
            t_ref, ref = reference(pa, pb)
            span = np.nanpercentile(ref, [1, 99])
            for source in ("6d", "9d"):
                out = os.path.join(work, f"{i}{j}{source}.json")
                ang = os.path.join(work, f"{i}{j}{source}.csv")
                t0 = time.monotonic()
                run = subprocess.run([args.elbowcal, "calibrate", pa, pb, "--format", "repoimu",
                                      "--drop-glitches", "--fusion", source, "--out", out,
                                      "--angles", ang], capture_output=True, text=True)
                seconds = time.monotonic() - t0
                if run.returncode == 0:
                    with open(out) as f:
                        res = json.load(f)
                    model = res["joint_model"]
                    spread = max(res["axis_spread_deg"].values())
                    err = error_std(ang, t_ref, ref)
                    robust = error_std(ang, t_ref, ref, robust=True)
                    # the gyro runs at the range, and the --after-saturation seconds after each
                    runs = [r for g in res["gyro_saturation"] for r in g["runs_t_s"]]
                    away = error_std(ang, t_ref, ref, leave_out=[
                        (a, b + args.after_saturation) for a, b in runs])
                    stated = max(res["angle_uncertainty_deg"].get(k, 0.0) for k in ("hinge", "fe", "ps"))
                    print(f"| seg{i}-seg{j} | {source} | answered | {model} | {spread:.2f} | "
                          f"{err:.2f} | {stated:.2f} | {robust:.2f} | {len(runs)} runs | {away:.2f} | "
                          f"{span[0]:.0f} to {span[1]:.0f} | {seconds:.2f} |")
                    ok = model == "hinge" and err <= 2.0
                    if runs and not err <= MAX_ERROR_TO_STATED * stated:
                        failures.append(f"seg{i}-seg{j} {source}: error std {err:.2f} deg above "
                                        f"{MAX_ERROR_TO_STATED} times the stated {stated:.2f}")
                    if runs and model == "hinge" and not away <= MAX_AWAY_ERROR_DEG:
                        failures.append(f"seg{i}-seg{j} {source}: error std away from the clipped "
                                        f"runs {away:.2f} deg above {MAX_AWAY_ERROR_DEG}")
                else:
                    reason = run.stderr.strip().splitlines()[-1] if run.stderr else "?"
                    print(f"| seg{i}-seg{j} | {source} | refused: {reason[:80]} | - | - | - | - | "
                          f"- | - | - | {span[0]:.0f} to {span[1]:.0f} | {seconds:.2f} |")
                    ok = False
                if (i, j) == (1, 2) and not ok:
                    failures.append(f"seg{i}-seg{j} {source}")
    if args.check and failures:
        print("FAILED: " + ", ".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
