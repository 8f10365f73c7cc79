#!/usr/bin/env python3
"""Pictures of elbowcal results (called by `elbowcal plot`; needs python3-matplotlib).

  plot.py trial --angles angles.csv --truth truth.json --out fig.png [--title T]
      the seed's Fig. 2: FE, carrying and PS angles, estimated (solid) against true (dashed),
      and the relative heading offset delta(t), tracked against the truth (injected or emergent);
      --truth rec.csv (a recording with reference angles, real data): against the reference,
      gaps where it has none, and the estimated delta(t) alone
  plot.py sweep DIR
      for each varied key of the sweep in DIR, each metric of trials.csv against it
      (median and interquartile range over all other keys and seeds): DIR/plots/KEY.png
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def fail(msg):
    print(f"elbowcal plot: error: {msg}", file=sys.stderr)
    sys.exit(2)


def read_csv(path):
    try:
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if not rows:
        fail(f"{path}: empty file")
    return rows[0], rows[1:]


def read_truth(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        fail(f"{path}: {e}")


def read_reference(path):
    """A recording's t and reference angles (NaN where a sample has none)."""
    header, rows = read_csv(path)
    names = ["t", "fe_deg", "carrying_deg", "ps_deg"]
    for n in names:
        if n not in header:
            fail(f"{path}: missing column '{n}' (a recording with reference angles)")
    col = {n: header.index(n) for n in names}

    def value(r, n):
        v = r[col[n]].strip()
        return float("nan") if v in ("", "nan", "NaN", "NAN", "-nan", "NA", "null") else float(v)

    try:
        return {n: [value(r, n) for r in rows] for n in names}
    except ValueError as e:
        fail(f"{path}: {e}")


def unwrap(deg):
    out = []
    for d in deg:
        out.append(d if not out else d + 360.0 * round((out[-1] - d) / 360.0))
    return out


def plot_trial(args):
    header, rows = read_csv(args.angles)
    need = ["t", "fe_deg", "carrying_deg", "ps_deg", "delta_deg"]
    for n in need:
        if n not in header:
            fail(f"{args.angles}: missing column '{n}'")
    col = {n: header.index(n) for n in need}

    def number(v, k):
        v = v.strip()
        if v in ("", "nan", "NaN", "NAN", "-nan", "NA", "null"):
            return float("nan")
        try:
            return float(v)
        except ValueError:
            fail(f"{args.angles}:{k + 2}: not a number: '{v}'")

    est = {n: [number(r[col[n]], k) for k, r in enumerate(rows)] for n in need}
    out_dir = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(out_dir):
        fail(f"--out {args.out}: no such directory {out_dir}")
    # a hinge answer (joint_model "hinge"): the FE column is the hinge angle, PS and carrying empty
    hinge = all(math.isnan(x) for x in est["ps_deg"]) and all(math.isnan(x) for x in est["carrying_deg"])
    truth = read_reference(args.truth) if args.truth.endswith(".csv") else read_truth(args.truth)
    if args.truth.endswith(".csv"):
        # the recording's rows at the angles' times (calibrate drops rows with a missing IMU value)
        at = {t: k for k, t in enumerate(truth["t"])}
        missing = [t for t in est["t"] if t not in at]
        if missing:
            fail(f"{args.angles}: t = {missing[0]} is not a sample of {args.truth}")
        truth = {n: [v[at[t]] for t in est["t"]] for n, v in truth.items()}
    if len(truth["t"]) != len(est["t"]):
        fail(f"{args.angles} has {len(est['t'])} rows but {args.truth} has {len(truth['t'])} samples")
    reference = "delta_deg" not in truth  # a recording's reference angles, no delta
    if not reference:
        # the tracked delta is wrapped to (-180, 180]: put it on the truth's branch
        d_est = [e + 360.0 * round((t - e) / 360.0) for e, t in zip(est["delta_deg"], truth["delta_deg"])]
    else:
        d_est = unwrap(est["delta_deg"])

    panels = [("fe_deg", "FE alpha [deg]"), ("carrying_deg", "carrying beta [deg]"), ("ps_deg", "PS gamma [deg]")]
    if hinge:
        panels = [("fe_deg", "hinge angle [deg]")]
    fig, axes = plt.subplots(len(panels) + 1, 1, figsize=(8, 3 + 2 * len(panels)), sharex=True)
    for ax, (key, label) in zip(axes, panels):
        err = [e - t for e, t in zip(est[key], truth[key]) if not math.isnan(t) and not math.isnan(e)]
        rms = math.sqrt(sum(x * x for x in err) / max(1, len(err)))
        ax.plot(est["t"], est[key], "-", color="C0", label="IMU (elbowcal)")
        ax.plot(truth["t"], truth[key], "--", color="C1", label="reference" if reference else "truth")
        ax.set_ylabel(label)
        ax.text(0.01, 0.05, f"RMS error {rms:.2f} deg", transform=ax.transAxes, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    ax = axes[-1]
    ax.plot(est["t"], d_est, "-", color="C0", label="tracked")
    if not reference:
        rms = math.sqrt(sum((e - t) ** 2 for e, t in zip(d_est, truth["delta_deg"])) / len(d_est))
        # the truth's delta: injected, or with a fusion source what the filter's output shows
        source = truth.get("orientation_source", "injected")
        label = "injected" if source == "injected" else f"truth (emergent, {source})"
        ax.plot(truth["t"], truth["delta_deg"], "--", color="C1", label=label)
        ax.text(0.01, 0.05, f"RMS error {rms:.2f} deg", transform=ax.transAxes, fontsize=8)
    else:
        ax.text(0.01, 0.05, "no reference for delta in a recording", transform=ax.transAxes, fontsize=8)
    ax.set_ylabel("delta [deg]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(args.title or "%s: estimated (solid) and %s (dashed)" %
                 ("Hinge angle" if hinge else "Elbow angles", "reference" if reference else "true"))
    fig.tight_layout()
    try:
        fig.savefig(args.out, dpi=110)
    except (OSError, ValueError) as e:
        fail(f"--out {args.out}: cannot write the figure: {e}")
    print(f"wrote {args.out}")


METRICS = [
    ("axis1_err_deg", "j1 error [deg]"),
    ("axis2_err_deg", "j2 error [deg]"),
    ("delta_rms_deg", "delta RMS error [deg]"),
    ("fe_rms_deg", "FE RMS error [deg]"),
    ("ps_rms_deg", "PS RMS error [deg]"),
    ("carrying_std_deg", "stdev(beta) [deg]"),
    ("identifiable", "identifiable [fraction]"),
    ("signs_ok", "signs right [fraction]"),
    ("solve_ms", "calibration time [ms]"),
]


def quantile(v, q):
    v = sorted(v)
    if not v:
        return float("nan")
    i = q * (len(v) - 1)
    lo, hi = math.floor(i), math.ceil(i)
    return v[lo] + (v[hi] - v[lo]) * (i - lo)


def plot_sweep(args):
    path = os.path.join(args.dir, "trials.csv")
    header, rows = read_csv(path)
    metric_names = {m for m, _ in METRICS}
    first_metric = header.index("axis1_err_deg") if "axis1_err_deg" in header else fail(f"{path}: not a trials.csv")
    keys = header[2:first_metric]
    if not keys:
        fail(f"{path}: the sweep varies no key (only seeds): nothing to plot against")
    out_dir = os.path.join(args.dir, "plots")
    os.makedirs(out_dir, exist_ok=True)
    for key in keys:
        kc = header.index(key)
        labels = []
        for r in rows:
            if r[kc] not in labels:
                labels.append(r[kc])
        try:
            xs = [float(x) for x in labels]
            numeric = True
        except ValueError:
            xs = list(range(len(labels)))
            numeric = False
        fig, axes = plt.subplots(3, 3, figsize=(13, 9.5))
        # one line per combination of the other varied keys (when there are few), else pooled
        others = [k for k in keys if k != key]
        combos = []
        for r in rows:
            c = tuple(r[header.index(k)] for k in others)
            if c not in combos:
                combos.append(c)
        if len(combos) > 6:
            combos = [None]
        for ax, (m, title) in zip(axes.flat, METRICS):
            if m not in header:
                ax.set_visible(False)
                continue
            mc = header.index(m)
            fraction = m in ("identifiable", "signs_ok")
            for ci, combo in enumerate(combos):
                def member(r):
                    return combo is None or tuple(r[header.index(k)] for k in others) == combo
                med, lo, hi = [], [], []
                for lab in labels:
                    v = [float(r[mc]) for r in rows if r[kc] == lab and member(r) and r[mc] != "nan"]
                    med.append(sum(v) / len(v) if fraction and v else quantile(v, 0.5))
                    lo.append(quantile(v, 0.25))
                    hi.append(quantile(v, 0.75))
                    ax.plot([xs[labels.index(lab)]] * len(v), v, ".", color=f"C{ci}", alpha=0.25, ms=3)
                name = "all" if combo is None or not others else ", ".join(f"{k.split('.')[-1]}={c}" for k, c in zip(others, combo))
                ax.plot(xs, med, "-o", color=f"C{ci}", ms=4, label=name + (" (fraction)" if fraction else " (median)"))
                if not fraction:
                    ax.fill_between(xs, lo, hi, color=f"C{ci}", alpha=0.15)
            if fraction:
                ax.set_ylim(-0.05, 1.05)
            elif m != "solve_ms":
                ax.set_yscale("symlog", linthresh=1.0)
            ax.set_title(title, fontsize=9)
            if not numeric:
                ax.set_xticks(xs)
                ax.set_xticklabels(labels, rotation=30, fontsize=7)
            ax.grid(alpha=0.3)
            ax.set_xlabel(key, fontsize=8)
        handles, names = axes.flat[0].get_legend_handles_labels()
        ncol = min(3 if max(len(n) for n in names) < 45 else 2, len(names))
        fig.legend(handles, names, loc="lower center", ncol=ncol, fontsize=8)
        fig.suptitle(f"sweep over {key}: each metric against it ({len(rows)} trials)")
        fig.tight_layout(rect=(0, 0.03 + 0.025 * ((len(names) + ncol - 1) // ncol), 1, 1))
        out = os.path.join(out_dir, key.replace("/", "_") + ".png")
        fig.savefig(out, dpi=100)
        plt.close(fig)
        print(f"wrote {out}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("trial")
    t.add_argument("--angles", required=True)
    t.add_argument("--truth", required=True)
    t.add_argument("--out", required=True)
    t.add_argument("--title", default="")
    s = sub.add_parser("sweep")
    s.add_argument("dir")
    args = p.parse_args()
    plot_trial(args) if args.cmd == "trial" else plot_sweep(args)


if __name__ == "__main__":
    main()
