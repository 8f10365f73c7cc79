#!/usr/bin/env python3
"""The simulator's soft pad beside the real foam pads it is fitted to; one table.

  soft_pad.py [--data DIR] [--elbowcal BIN] [--seeds N] [--fit] [--check] [--skip-code N]

The shared chain recordings (DIR, default ../shared/realdata beside the repository) hold a rigid
and a foam IMU on each of four segments at once (chain_t1_rigid_24 and chain_t1_foam_24 are the
same motion). The foam IMU's rate minus its rigid twin's, turned into the foam IMU's coordinates
(the rotation between them fitted to the two rates), is the pad's wobble. For each real segment and
for scenarios/soft_pad.yaml (seeds 1..N, each beside its rigid twin: the same scenario without
the pads, whose motion and noise are the same draws) the table shows the wobble's RMS rate against
the segment's, the share of its power above 8 Hz and its peak frequency; then, per recording,
`elbowcal calibrate` with the gyros as recorded (--gyro-lowpass off: the degenerate answer's
carrying angle where refused) and with the default (the cut-off, the axis spread, the RMS
residual, the FE / PS error std against the reference or the truth).

--fit: also fits the pad model of PadParams to each real segment's wobble (the rate response of
theta'' + 2 zeta w_n theta' + w_n^2 theta = drive to the rigid twin's angular acceleration and
the site's acceleration tipping it about x and y; resonance and damping by a grid, the gains by
least squares): what scenarios/soft_pad.yaml takes its numbers from.

--check: exit 1 unless the simulated wobble peaks within 9 to 13 Hz with at least 70 % of its
power above 8 Hz, as the real pads' does, and the gyros as recorded are refused on every real
foam recording and every simulated seed. Without the chain recordings it says so in one line and
exits with --skip-code (default 0).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

import realdata  # (this folder's: its CSV reader and error std)

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAIRS = {"24": ("seg2", "seg4"), "35": ("seg3", "seg5")}


def read_csv(path):
    """a CSV as columns of numpy arrays (realdata.py's reader)"""
    return {name: np.array(values) for name, values in realdata.read_table(path).items()}


def vectors(table, prefix):
    return np.stack([table[f"{prefix}_{c}"] for c in "xyz"], axis=1)


def fit_rotation(a, b):
    """R with b ~ R a (Kabsch)"""
    u, _, vt = np.linalg.svd(a.T @ b)
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    return vt.T @ d @ u.T


def wobble_stats(wobble, segment, rate_hz):
    n_fft = 256
    window = np.hanning(n_fft)
    freq = np.fft.rfftfreq(n_fft, 1.0 / rate_hz)
    power = np.zeros(len(freq))
    for start in range(0, len(wobble) - n_fft, n_fft // 2):
        for k in range(3):
            x = wobble[start:start + n_fft, k]
            power += np.abs(np.fft.rfft((x - x.mean()) * window)) ** 2
    rms = math.sqrt((wobble ** 2).sum(axis=1).mean())
    seg = math.sqrt((segment ** 2).sum(axis=1).mean())
    return {"wobble_rad_s": rms, "share": rms / seg, "above_8hz": power[freq >= 8].sum() / power.sum(),
            "peak_hz": freq[1:][np.argmax(power[1:])]}


def rate_response(drive, dt, wn, zeta, substeps=8):
    """theta' of theta'' + 2 zeta wn theta' + wn^2 theta = drive, the drive interpolated linearly
    between samples (held at each substep's middle)"""
    h = dt / substeps
    a = np.array([[0.0, 1.0], [-wn * wn, -2 * zeta * wn]])
    # exp(A h) by its series (the 2 x 2 system, wn h < 1)
    ad, term = np.eye(2), np.eye(2)
    for i in range(1, 20):
        term = term @ a * (h / i)
        ad = ad + term
    bd = np.linalg.solve(a, ad - np.eye(2)) @ np.array([0.0, 1.0])
    state, out = np.zeros(2), np.zeros(len(drive))
    for k in range(1, len(drive)):
        for j in range(substeps):
            u = drive[k - 1] + (drive[k] - drive[k - 1]) * (j + 0.5) / substeps
            state = ad @ state + bd * u
        out[k] = state[1]
    return out


def fit_pad(wobble, segment, acc, rate_hz):
    dt = 1.0 / rate_hz
    alpha = np.gradient(segment, dt, axis=0)
    tip = np.stack([-acc[:, 1], acc[:, 0]], axis=1)  # z x f about x and y
    tip -= tip.mean(axis=0)
    best = None
    for f_hz in np.arange(8.0, 14.01, 0.5):
        for zeta in (0.05, 0.1, 0.15, 0.2, 0.3):
            wn = 2 * math.pi * f_hz
            err, gains = 0.0, []
            for k in range(3):
                cols = [rate_response(-alpha[:, k], dt, wn, zeta)]
                if k < 2:
                    cols.append(rate_response(tip[:, k], dt, wn, zeta))
                x = np.stack(cols, axis=1)
                g = np.linalg.lstsq(x, wobble[:, k], rcond=None)[0]
                err += float(((wobble[:, k] - x @ g) ** 2).sum())
                gains.append(g)
            if best is None or err < best[0]:
                best = (err, f_hz, zeta, gains)
    err, f_hz, zeta, gains = best
    return {"natural_hz": f_hz, "damping_ratio": zeta,
            "inertial": [round(float(g[0]), 2) for g in gains],
            "tilt_per_m_s2": [round(float(gains[0][1]), 1), round(float(gains[1][1]), 1), 0.0],
            "explained": 1 - err / float((wobble ** 2).sum())}


def calibrate(binary, recording, work, extra=()):
    out, angles = os.path.join(work, "r.json"), os.path.join(work, "a.csv")
    p = subprocess.run([binary, "calibrate", recording, "--out", out, "--angles", angles, *extra],
                       capture_output=True, text=True)
    row = {"exit": p.returncode}
    if p.returncode != 0:
        row["reason"] = p.stderr.strip().split("cannot calibrate: ")[-1]
        return row
    r = json.load(open(out))
    row.update(lowpass_hz=r.get("gyro_lowpass_hz", 0.0), spread_deg=max(r["axis_spread_deg"].values()),
               rms_residual=r["rms_residual"], angles=read_csv(angles))
    return row


def carrying_of(reason):
    marker = "implausible carrying angle: "
    return reason.split(marker)[1].split(" deg")[0] + " deg" if marker in reason else reason[:40]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=os.path.join(os.path.dirname(REPO), "shared", "realdata"))
    ap.add_argument("--elbowcal", default=os.path.join(REPO, "build", "apps", "elbowcal"))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--fit", action="store_true")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--skip-code", type=int, default=0)
    args = ap.parse_args()
    if not os.path.exists(os.path.join(args.data, "chain_t1_foam_24.csv")):
        print(f"soft_pad: skipped: no chain recordings in {args.data}")
        return args.skip_code
    problems = []
    print("| pad | wobble RMS rate [rad/s] | of the segment's | power above 8 Hz | peak [Hz] |")
    print("|---|---|---|---|---|")
    for pair, segments in PAIRS.items():
        rigid = read_csv(os.path.join(args.data, f"chain_t1_rigid_{pair}.csv"))
        foam = read_csv(os.path.join(args.data, f"chain_t1_foam_{pair}.csv"))
        rate = 1.0 / np.median(np.diff(rigid["t"]))
        for i, name in enumerate(segments, start=1):
            wr, wf = vectors(rigid, f"gyr{i}"), vectors(foam, f"gyr{i}")
            r = fit_rotation(wr, wf)
            segment = wr @ r.T
            s = wobble_stats(wf - segment, segment, rate)
            print(f"| real foam, {name} | {s['wobble_rad_s']:.2f} | {100 * s['share']:.0f} % | "
                  f"{100 * s['above_8hz']:.0f} % | {s['peak_hz']:.1f} |")
            if args.fit:
                fit = fit_pad(wf - segment, segment, vectors(rigid, f"acc{i}") @ r.T, rate)
                print(f"|   fit: {json.dumps(fit)} | | | | |")
    with tempfile.TemporaryDirectory() as work:
        sims = []
        scenario = os.path.join(REPO, "scenarios", "soft_pad.yaml")
        twin = os.path.join(work, "rigid_twin.yaml")
        text = open(scenario).read().replace("natural_hz: 11", "natural_hz: 0")
        open(twin, "w").write(text)
        for seed in range(1, args.seeds + 1):
            paths = {}
            for label, sc in (("pad", scenario), ("rigid", twin)):
                rec, truth = (os.path.join(work, f"{label}{seed}.{e}") for e in ("csv", "json"))
                subprocess.run([args.elbowcal, "simulate", "--scenario", sc, "--seed", str(seed),
                                "--out", rec, "--truth", truth], check=True, capture_output=True)
                paths[label] = (rec, truth)
            pad, rigid = read_csv(paths["pad"][0]), read_csv(paths["rigid"][0])
            for i in (1, 2):
                segment = vectors(rigid, f"gyr{i}")
                s = wobble_stats(vectors(pad, f"gyr{i}") - segment, segment, 40.0)
                print(f"| simulated, seed {seed}, sensor {i} | {s['wobble_rad_s']:.2f} | "
                      f"{100 * s['share']:.0f} % | {100 * s['above_8hz']:.0f} % | {s['peak_hz']:.1f} |")
                if not (9 <= s["peak_hz"] <= 13 and s["above_8hz"] >= 0.7):
                    problems.append(f"simulated seed {seed} sensor {i}: wobble unlike the real pads'")
            sims.append((seed, paths["pad"]))
        print()
        print("| recording | gyros as recorded | default: low-pass [Hz] | axis spread [deg] | "
              "RMS residual [rad/s] | FE / PS error std [deg] |")
        print("|---|---|---|---|---|---|")
        runs = [(f"real foam seg{a[-1]}-seg{b[-1]}", os.path.join(args.data, f"chain_t1_foam_{p}.csv"),
                 os.path.join(args.data, f"chain_t1_foam_{p}.reference.csv")) for p, (a, b) in PAIRS.items()]
        runs += [(f"simulated, seed {seed}", rec, truth) for seed, (rec, truth) in sims]
        for label, rec, ref in runs:
            raw = calibrate(args.elbowcal, rec, work, ["--gyro-lowpass", "off"])
            verdict = "answered" if raw["exit"] == 0 else f"refused ({carrying_of(raw['reason'])})"
            if raw["exit"] == 0:
                problems.append(f"{label}: answered with the gyros as recorded")
            d = calibrate(args.elbowcal, rec, work)
            if d["exit"] != 0:
                print(f"| {label} | {verdict} | refused: {d['reason'][:60]} | | | |")
                continue
            if ref.endswith(".json"):
                t = json.load(open(ref))
                fe = realdata.error_std(d["angles"]["fe_deg"], t["fe_deg"])
                ps = realdata.error_std(d["angles"]["ps_deg"], t["ps_deg"])
            else:
                r = read_csv(ref)
                fe = realdata.error_std(d["angles"]["fe_deg"], r["hinge1_deg"])
                ps = realdata.error_std(d["angles"]["ps_deg"], r["hinge2_deg"])
            print(f"| {label} | {verdict} | {d['lowpass_hz']:.2f} | {d['spread_deg']:.2f} | "
                  f"{d['rms_residual']:.3f} | {fe:.2f} / {ps:.2f} |")
    if args.check and problems:
        for p in problems:
            print(f"soft_pad: {p}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
