#!/usr/bin/env python3
"""elbowcal on real recordings: every recording of a folder's index.json from the file's
quaternions, --fusion 6d and --fusion 9d, against the optical reference; one table.

  realdata.py [--data DIR] [--elbowcal BIN] [--out DIR] [--check] [--no-plots] [--options]
              [--online] [--skip-code N]

DIR (default ../shared/realdata beside the repository) holds index.json: per recording its CSV
(elbowcal's format), the reference CSV (t, hinge1_deg, hinge2_deg: the optical rotation about
each hinge; offsets and signs are the optical frames', so the FE / PS errors are the standard
deviations of the difference at the better sign), the mount and the nominal axes in sensor
coordinates. Where DIR has human_arm_lpms.csv it is run too (with the LPMS column map of
examples/column_maps): no reference, so the table shows how the three orientation sources agree.

Columns: verdict (exit status, or the reason's start), the cut-off of the constraint's gyro
low-pass, the stated uncertainty (the jackknife axis spread), each axis' angle to nominal, the FE
and PS error std against the reference, the reference's lag (the optical clock's offset from the
IMUs', within 0.1 s: the one at which the FE and PS errors' variances are smallest together)
and the error std with the reference so aligned, the angles' stated uncertainty, the carrying
angle and the wall time of the run.

--options: also each heading model, loss and switch (OPTION_SETS) from the file's quaternions on
the seg2-seg4 recordings, whose heading the constraint sees least; under --check each must answer
within the same bound or refuse.

--online: also the online calibrator on each chain recording (file quaternions): the share of
samples whose window is ready, the first ready time, the FE / PS error std over the ready rows
(over the second half's, and with the reference at the lag the offline answer found), beside
the median uncertainty the ready windows state and the offline answer's error std (the target:
within 1.5x of it); under --check each must be ready within ONLINE_FIRST_READY_S with its error
std at most ONLINE_MAX_RATIO times offline's against the reference as recorded and
ONLINE_MAX_RATIO_ALIGNED times against the aligned reference, FE and PS.

--check: exit 1 unless every chain recording is answered from every source with FE and PS error
std of at most 6 deg and the error std against the aligned reference between a third of and twice
the stated uncertainty, rigid mounts' axes within 5 deg of nominal, and the human arm answered
from the file's quaternions. The seed's Fig. 2 against the reference is drawn for one rigid and one
foam recording into OUT (default out/realdata) unless --no-plots.
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOURCES = ["file", "6d", "9d"]
MAX_ANGLE_STD_DEG = 6.0
MAX_RIGID_AXIS_DEG = 5.0
# --check: the error std against the aligned reference over the stated uncertainty, FE and PS
COVERAGE_RANGE = (1 / 3, 2.0)
# --check --online: ready this soon, and its error std at most this times offline's (against the
# reference as recorded; aligned, where the one sample of lag no longer hides the rest)
ONLINE_FIRST_READY_S = 20.0
ONLINE_MAX_RATIO = 1.5
ONLINE_MAX_RATIO_ALIGNED = 2.0
# --options: every heading model, loss and switch, each answering within MAX_ANGLE_STD_DEG or refusing
OPTION_SETS = [["--heading-model", m] for m in ("linear", "pwl", "spline", "smoother")] + \
    [["--loss", "huber"], ["--loss", "cauchy"], ["--loss", "cauchy", "--loss-scale", "1e-6"],
     ["--gyro-heading", "off"], ["--gyro-heading", "on"], ["--gyro-lowpass", "off"],
     ["--solver", "ceres"],
     # the orientations fused here with the gyros as recorded: on foam the degenerate answer
     ["--fusion", "6d", "--gyro-lowpass", "off"]]


def fail(msg):
    print(f"realdata: error: {msg}", file=sys.stderr)
    sys.exit(2)


def read_table(path):
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    if not rows:
        fail(f"{path}: empty file")
    header = rows[0]

    def number(v):
        v = v.strip()
        return float("nan") if v in ("", "nan", "NaN") else float(v)

    return {name: [number(r[i]) for r in rows[1:]] for i, name in enumerate(header)}


def wrap180(x):
    return (x + 180.0) % 360.0 - 180.0


def error_std(est, ref):
    """std of est - s ref at the better sign s, the difference wrapped about its own median"""
    best = float("inf")
    for s in (1.0, -1.0):
        d = [wrap180(e - s * r) for e, r in zip(est, ref) if not (math.isnan(e) or math.isnan(r))]
        if len(d) < 2:
            return float("nan")
        m = sorted(d)[len(d) // 2]
        d = [wrap180(x - m) for x in d]
        mean = sum(d) / len(d)
        best = min(best, math.sqrt(sum((x - mean) ** 2 for x in d) / (len(d) - 1)))
    return best


def shifted(ref, lag):
    """ref (one sample per row, uniform rows) lag rows later, linearly interpolated across the
    wrap (NaN where a neighbour is NaN or outside)"""
    whole = math.floor(lag)
    frac = lag - whole
    out = []
    for k in range(len(ref)):
        i = k + whole
        if i < 0 or i + 1 >= len(ref) or math.isnan(ref[i]) or math.isnan(ref[i + 1]):
            out.append(float("nan"))
        else:
            out.append(ref[i] + frac * wrap180(ref[i + 1] - ref[i]))
    return out


def reference_lag(angles, reference, max_lag_s=0.1):
    """The optical clock's offset from the IMUs': the lag [s] of the reference (one grid of 5 ms,
    then 1 ms about the best) at which the FE and PS errors' variances are smallest together,
    and the FE / PS error std there. Both hinges share it (one optical system)."""
    t = angles["t"]
    dt = (t[-1] - t[0]) / (len(t) - 1)

    def cost(lag_s):
        fe = error_std(angles["fe_deg"], shifted(reference["hinge1_deg"], lag_s / dt))
        ps = error_std(angles["ps_deg"], shifted(reference["hinge2_deg"], lag_s / dt))
        return fe * fe + ps * ps, fe, ps

    grid = [i * 0.005 for i in range(-round(max_lag_s / 0.005), round(max_lag_s / 0.005) + 1)]
    best = min(grid, key=lambda lag: cost(lag)[0])
    best = min((best + i * 0.001 for i in range(-4, 5)), key=lambda lag: cost(lag)[0])
    _, fe, ps = cost(best)
    return best, fe, ps


def axis_error_deg(j, nominal):
    dot = abs(sum(a * b for a, b in zip(j, nominal))) / math.sqrt(sum(b * b for b in nominal))
    return math.degrees(math.acos(min(1.0, dot)))


def calibrate(binary, recording, source, work, extra=()):
    out, angles = os.path.join(work, "r.json"), os.path.join(work, "a.csv")
    for p in (out, angles):
        if os.path.exists(p):
            os.remove(p)
    cmd = [binary, "calibrate", recording, "--fusion", source, "--out", out, "--angles", angles]
    t0 = time.monotonic()
    p = subprocess.run(cmd + list(extra), capture_output=True, text=True)
    seconds = time.monotonic() - t0
    row = {"source": source, "exit": p.returncode, "seconds": seconds}
    if p.returncode != 0:
        reason = p.stderr.strip().split("cannot calibrate: ")[-1]
        row["verdict"] = f"refused: {reason[:60]}" if p.returncode == 3 else f"exit {p.returncode}"
        return row, None
    result = json.load(open(out))
    row["verdict"] = "answered"
    row["lowpass_hz"] = result.get("gyro_lowpass_hz", 0.0)
    row["spread_deg"] = max(result["axis_spread_deg"].values())
    if result.get("joint_model", "elbow") != "elbow":
        row["verdict"] = f"answered as a {result['joint_model']}"
        return row, None
    row["carrying_deg"] = result["carrying_angle_deg"]
    row["j1"], row["j2"] = result["j1"], result["j2"]
    row["unc_fe_deg"] = result["angle_uncertainty_deg"]["fe"]
    row["unc_ps_deg"] = result["angle_uncertainty_deg"]["ps"]
    return row, read_table(angles)


def plot_fig2(angles, reference, title, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    t = angles["t"]
    panels = [("fe_deg", "hinge1_deg", "FE alpha [deg]"), ("carrying_deg", None, "carrying beta [deg]"),
              ("ps_deg", "hinge2_deg", "PS gamma [deg]")]
    for ax, (key, ref_key, label) in zip(axes, panels):
        est = angles[key]
        ax.plot(t, est, "-", color="C0", label="IMU (elbowcal)")
        if ref_key:
            ref = reference[ref_key]
            # the reference on the estimate's sign and offset (the optical frames' are arbitrary)
            s = min((1.0, -1.0), key=lambda s: error_std(est, [s * r for r in ref]))
            d = [wrap180(e - s * r) for e, r in zip(est, ref) if not math.isnan(r)]
            offset = sorted(d)[len(d) // 2]
            aligned = [s * r + offset if not math.isnan(r) else float("nan") for r in ref]
            aligned = [a + 360.0 * round((e - a) / 360.0) if not math.isnan(a) else a
                       for a, e in zip(aligned, est)]
            ax.plot(t, aligned, "--", color="C1", label="optical reference (sign, offset aligned)")
            ax.text(0.01, 0.05, f"error std {error_std(est, ref):.2f} deg", transform=ax.transAxes,
                    fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def online_table(args, index, rows, work, problems):
    """the online calibrator's ready rows against the reference and its stated uncertainty"""
    offline = {(r["recording"], r["source"]): r for r in rows if "fe_std_deg" in r and "options" not in r}
    print("| recording | mount | ready | first ready [s] | FE / PS error std, ready rows [deg] "
          "| the same, 2nd half [deg] | the same, reference aligned [deg] "
          "| stated FE / PS, median [deg] | offline FE / PS [deg] | offline, reference aligned [deg] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for entry in index:
        recording = os.path.join(args.data, entry["recording"])
        reference = read_table(os.path.join(args.data, entry["reference"]))
        name = entry["recording"].rsplit(".", 1)[0]
        angles_path = os.path.join(work, "online.csv")
        if os.path.exists(angles_path):
            os.remove(angles_path)
        cmd = [args.elbowcal, "calibrate", recording, "--online", "--angles", angles_path,
               "--out", os.path.join(work, "online.json")]
        done = subprocess.run(cmd, capture_output=True, text=True)
        row = {"recording": name, "mount": entry["mount"], "options": "--online", "exit": done.returncode}
        rows.append(row)
        if not os.path.isfile(angles_path):
            print(f"| {name} | {entry['mount']} | exit {done.returncode} | | | | | | | |")
            problems.append(f"{name} --online: exit {done.returncode}")
            continue
        angles = read_table(angles_path)
        n = len(angles["t"])
        ready = [k for k in range(n) if angles["ready"][k] == 1]
        if not ready:
            print(f"| {name} | {entry['mount']} | never | | | | | | | |")
            problems.append(f"{name} --online: never ready")
            continue

        off = offline.get((name, "file"))

        def stds(ks, ref):
            return (error_std([angles["fe_deg"][k] for k in ks], [ref["hinge1_deg"][k] for k in ks]),
                    error_std([angles["ps_deg"][k] for k in ks], [ref["hinge2_deg"][k] for k in ks]))

        fe, ps = stds(ready, reference)
        fe2, ps2 = stds([k for k in ready if k >= n // 2], reference)
        # the reference at the optical clock's offset the offline answer found
        t = angles["t"]
        rows_late = (off["reference_lag_ms"] * 1e-3 if off else 0.0) / ((t[-1] - t[0]) / (n - 1))
        aligned = {key: shifted(reference[key], rows_late) for key in ("hinge1_deg", "hinge2_deg")}
        fea, psa = stds(ready, aligned)
        ufe = statistics.median(angles["fe_uncertainty_deg"][k] for k in ready)
        ups = statistics.median(angles["ps_uncertainty_deg"][k] for k in ready)
        row.update(ready_share=len(ready) / n, first_ready_s=angles["t"][ready[0]] - angles["t"][0],
                   fe_std_deg=fe, ps_std_deg=ps, fe_std_aligned_deg=fea, ps_std_aligned_deg=psa,
                   unc_fe_deg=ufe, unc_ps_deg=ups)
        off_text = (f"{off['fe_std_deg']:.2f} / {off['ps_std_deg']:.2f} | "
                    f"{off['fe_std_aligned_deg']:.2f} / {off['ps_std_aligned_deg']:.2f}"
                    if off else "refused | refused")
        print(f"| {name} | {entry['mount']} | {100 * len(ready) / n:.0f} % | {row['first_ready_s']:.1f} "
              f"| {fe:.2f} / {ps:.2f} | {fe2:.2f} / {ps2:.2f} | {fea:.2f} / {psa:.2f} "
              f"| {ufe:.2f} / {ups:.2f} | {off_text} |")
        if row["first_ready_s"] > ONLINE_FIRST_READY_S:
            problems.append(f"{name} --online: first ready at {row['first_ready_s']:.1f} s "
                            f"(at most {ONLINE_FIRST_READY_S} s)")
        if off:
            for axis, value, key, ratio, against in (
                    ("FE", fe, "fe_std_deg", ONLINE_MAX_RATIO, "the reference as recorded"),
                    ("PS", ps, "ps_std_deg", ONLINE_MAX_RATIO, "the reference as recorded"),
                    ("FE", fea, "fe_std_aligned_deg", ONLINE_MAX_RATIO_ALIGNED, "the aligned reference"),
                    ("PS", psa, "ps_std_aligned_deg", ONLINE_MAX_RATIO_ALIGNED, "the aligned reference")):
                limit = ratio * off[key]
                if not value <= limit:
                    problems.append(f"{name} --online: {axis} error std {value:.2f} deg against "
                                    f"{against}, above {ratio} times offline's ({limit:.2f} deg)")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default=os.path.join(os.path.dirname(REPO), "shared", "realdata"))
    p.add_argument("--elbowcal", default=os.path.join(REPO, "build", "apps", "elbowcal"))
    p.add_argument("--out", default=os.path.join(REPO, "out", "realdata"))
    p.add_argument("--check", action="store_true")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--options", action="store_true",
                   help="also every heading model, loss and switch on the seg2-seg4 recordings")
    p.add_argument("--online", action="store_true",
                   help="also the online calibrator on each chain recording, against the offline answer")
    p.add_argument("--skip-code", type=int, default=0, help="exit status where DIR has no index.json")
    args = p.parse_args()
    index_path = os.path.join(args.data, "index.json")
    if not os.path.isfile(index_path):
        print(f"realdata: skipped: no {index_path}")
        return args.skip_code
    if not os.access(args.elbowcal, os.X_OK):
        fail(f"{args.elbowcal}: not an executable (build first: scripts/setup)")
    try:
        index = json.load(open(index_path))
    except ValueError as e:
        fail(f"{index_path}: {e}")
    os.makedirs(args.out, exist_ok=True)
    problems, rows = [], []
    print("| recording | mount | source | verdict | low-pass [Hz] | stated axis SE [deg] | j1 / j2 to nominal [deg] "
          "| FE / PS error std [deg] | reference lag [ms] | FE / PS error std, reference aligned [deg] "
          "| stated FE / PS uncertainty [deg] | carrying [deg] | time [s] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as work:
        for entry in index:
            recording = os.path.join(args.data, entry["recording"])
            reference = read_table(os.path.join(args.data, entry["reference"]))
            name = entry["recording"].rsplit(".", 1)[0]
            for source in SOURCES:
                row, angles = calibrate(args.elbowcal, recording, source, work)
                row.update(recording=name, mount=entry["mount"])
                if angles is not None:
                    row["j1_err_deg"] = axis_error_deg(row["j1"], entry["j1_nominal"])
                    row["j2_err_deg"] = axis_error_deg(row["j2"], entry["j2_nominal"])
                    row["fe_std_deg"] = error_std(angles["fe_deg"], reference["hinge1_deg"])
                    row["ps_std_deg"] = error_std(angles["ps_deg"], reference["hinge2_deg"])
                    lag, row["fe_std_aligned_deg"], row["ps_std_aligned_deg"] = reference_lag(angles, reference)
                    row["reference_lag_ms"] = 1e3 * lag
                    print(f"| {name} | {entry['mount']} | {source} | answered | {row['lowpass_hz']:.2f} "
                          f"| {row['spread_deg']:.2f} | {row['j1_err_deg']:.1f} / {row['j2_err_deg']:.1f} "
                          f"| {row['fe_std_deg']:.2f} / {row['ps_std_deg']:.2f} "
                          f"| {row['reference_lag_ms']:+.0f} | {row['fe_std_aligned_deg']:.2f} / "
                          f"{row['ps_std_aligned_deg']:.2f} "
                          f"| {row['unc_fe_deg']:.2f} / {row['unc_ps_deg']:.2f} | {row['carrying_deg']:.1f} "
                          f"| {row['seconds']:.2f} |")
                    if max(row["fe_std_deg"], row["ps_std_deg"]) > MAX_ANGLE_STD_DEG:
                        problems.append(f"{name} {source}: FE / PS error std above {MAX_ANGLE_STD_DEG} deg")
                    for angle in ("fe", "ps"):
                        ratio = row[f"{angle}_std_aligned_deg"] / row[f"unc_{angle}_deg"]
                        if not COVERAGE_RANGE[0] <= ratio <= COVERAGE_RANGE[1]:
                            problems.append(f"{name} {source}: {angle.upper()} error std (reference "
                                            f"aligned) {ratio:.2f} times the stated uncertainty")
                    if entry["mount"] == "rigid" and max(row["j1_err_deg"], row["j2_err_deg"]) > MAX_RIGID_AXIS_DEG:
                        problems.append(f"{name} {source}: axes more than {MAX_RIGID_AXIS_DEG} deg from nominal")
                    if source == "file" and not args.no_plots and name.endswith("_24"):
                        path = os.path.join(args.out, f"fig2_{name}.png")
                        plot_fig2(angles, reference, f"{name} ({entry['mount']} mount), file quaternions", path)
                        row["figure"] = path
                else:
                    print(f"| {name} | {entry['mount']} | {source} | {row['verdict']} | | | | | | | | | {row['seconds']:.2f} |")
                    problems.append(f"{name} {source}: {row['verdict']}")
                rows.append(row)
        human = os.path.join(args.data, "human_arm_lpms.csv")
        if os.path.isfile(human):
            columns = os.path.join(REPO, "examples", "column_maps", "lpms_0_upper.yaml")
            answers = {}
            for source in SOURCES:
                row, angles = calibrate(args.elbowcal, human, source, work, ["--columns", columns])
                row.update(recording="human_arm_lpms", mount="human arm")
                rows.append(row)
                if angles is None:
                    print(f"| human_arm_lpms | human arm | {source} | {row['verdict']} | | | | | | | | | {row['seconds']:.2f} |")
                    if source == "file":
                        problems.append(f"human_arm_lpms file: {row['verdict']}")
                    continue
                answers[source] = row
                agree = ""
                if source != "file" and "file" in answers:
                    f = answers["file"]
                    agree = (f"{axis_error_deg(row['j1'], f['j1']):.1f} / {axis_error_deg(row['j2'], f['j2']):.1f}"
                             " (to the file's)")
                print(f"| human_arm_lpms | human arm | {source} | answered | {row['lowpass_hz']:.2f} "
                      f"| {row['spread_deg']:.2f} | {agree or 'no nominal axes'} | no reference | | "
                      f"| {row['unc_fe_deg']:.2f} / {row['unc_ps_deg']:.2f} "
                      f"| {row['carrying_deg']:.1f} | {row['seconds']:.2f} |")
        if args.options:
            print()
            print("| recording | options | verdict | stated axis SE [deg] | FE / PS error std [deg] | time [s] |")
            print("|---|---|---|---|---|---|")
            for entry in index:
                if not entry["recording"].endswith("_24.csv"):
                    continue  # the pair whose heading the constraint sees least
                recording = os.path.join(args.data, entry["recording"])
                reference = read_table(os.path.join(args.data, entry["reference"]))
                name = entry["recording"].rsplit(".", 1)[0]
                for options in OPTION_SETS:
                    source, extra = "file", list(options)
                    if "--fusion" in extra:  # (calibrate passes the source as --fusion)
                        at = extra.index("--fusion")
                        source = extra[at + 1]
                        del extra[at:at + 2]
                    row, angles = calibrate(args.elbowcal, recording, source, work, extra)
                    row.update(recording=name, options=" ".join(options))
                    rows.append(row)
                    if angles is None:
                        print(f"| {name} | {row['options']} | {row['verdict']} | | | {row['seconds']:.2f} |")
                        continue
                    row["fe_std_deg"] = error_std(angles["fe_deg"], reference["hinge1_deg"])
                    row["ps_std_deg"] = error_std(angles["ps_deg"], reference["hinge2_deg"])
                    print(f"| {name} | {row['options']} | answered | {row['spread_deg']:.2f} "
                          f"| {row['fe_std_deg']:.2f} / {row['ps_std_deg']:.2f} | {row['seconds']:.2f} |")
                    if max(row["fe_std_deg"], row["ps_std_deg"]) > MAX_ANGLE_STD_DEG:
                        problems.append(f"{name} {row['options']}: answered with FE / PS error std above "
                                        f"{MAX_ANGLE_STD_DEG} deg (a confident wrong answer)")
        if args.online:
            print()
            online_table(args, index, rows, work, problems)
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(rows, f, indent=1)
    if args.check and problems:
        for msg in problems:
            print(f"realdata: FAIL {msg}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
