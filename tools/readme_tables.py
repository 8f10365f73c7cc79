#!/usr/bin/env python3
"""The sweep tables of docs/results.md, from the sweeps' trials.csv.

    for f in scenarios/sweeps/*.yaml; do elbowcal sweep $f --out out/$(basename $f .yaml); done
    tools/readme_tables.py out            # prints every table docs/results.md shows

Cells are the median over the seeds of a combination, with the maximum in brackets; "axis err"
is the larger of the two axis errors of a trial; angle and heading metrics are taken over the
identifiable trials only (as in summary.md), axis errors over all trials.
"""
import csv
import math
import os
import sys


def read(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def num(row, key):
    if key == "axis_err":
        return max(float(row["axis1_err_deg"]), float(row["axis2_err_deg"]))
    return float(row[key])


def cell(rows, key):
    if key in ("identifiable", "hinge"):
        return f"{round(100 * sum(float(r[key]) for r in rows) / len(rows))}%"
    if key != "axis_err" and not key.startswith("axis"):
        rows = [r for r in rows if float(r["identifiable"]) > 0]
    values = sorted(v for v in (num(r, key) for r in rows) if not math.isnan(v))
    if not values:
        return "-"
    n = len(values)
    median = values[n // 2] if n % 2 else 0.5 * (values[n // 2 - 1] + values[n // 2])
    return f"{median:.2f} ({values[-1]:.2f})"


def table(trials, row_key, columns, split_key=None):
    """columns: (header, metric, split value or None)"""
    levels = []
    for r in trials:
        if r[row_key] not in levels:
            levels.append(r[row_key])
    out = ["| " + row_key + " | " + " | ".join(h for h, _, _ in columns) + " |",
           "|---" * (len(columns) + 1) + "|"]
    for level in levels:
        cells = []
        for _, metric, split in columns:
            rows = [r for r in trials if r[row_key] == level and
                    (split is None or r[split_key] == split)]
            cells.append(cell(rows, metric) if rows else "-")
        out.append(f"| {level} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def linear_vs_auto(trials, row_key):
    cols = []
    for header, metric in (("axis err", "axis_err"), ("delta RMS", "delta_rms_deg"),
                           ("FE RMS", "fe_rms_deg")):
        for model in ("linear", "auto"):
            cols.append((f"{header}, {model}", metric, model))
    return table(trials, row_key, cols, "estimator.heading_model")


PLAIN = [("identifiable", "identifiable", None), ("axis err [deg]", "axis_err", None),
         ("delta RMS [deg]", "delta_rms_deg", None), ("FE RMS [deg]", "fe_rms_deg", None),
         ("PS RMS [deg]", "ps_rms_deg", None)]


def lowpass_table(trials, row_key):
    """the soft-mount sweeps: each metric with the constraint's gyros as recorded and low-passed"""
    cols = []
    for header, metric in (("identifiable", "identifiable"), ("axis err", "axis_err"),
                           ("FE RMS", "fe_rms_deg"), ("PS RMS", "ps_rms_deg")):
        for lp in ("off", "auto"):
            cols.append((f"{header}, low-pass {lp}", metric, lp))
    return table(trials, row_key, cols, "estimator.gyro_lowpass")


def main(root):
    def trials(name):
        path = os.path.join(root, name, "trials.csv")
        return read(path) if os.path.exists(path) else None

    for name, key in (("heading_period", "heading.s2.period_s"),
                      ("heading_amplitude", "heading.s2.amplitude_deg"),
                      ("heading_jumps", "heading.s2.jump_min_deg"),
                      ("heading_wander", "heading.s2.amplitude_deg")):
        t = trials(name)
        if not t:
            continue
        if "estimator.gyro_heading" not in t[0]:
            print(f"**{name}**\n\n{linear_vs_auto(t, key)}\n")
            continue
        for g in ("off", "auto"):
            part = [r for r in t if r["estimator.gyro_heading"] == g]
            print(f"**{name}**, gyro_heading {g}\n\n{linear_vs_auto(part, key)}\n")
    for name, key in (("heading_rate", "heading.s2.rate_deg_s"),
                      ("inclination_noise", "sensors.orientation.inclination_deg"),
                      ("gyro_noise", "sensors.gyro.noise_density_rad_s_sqrthz"),
                      ("duration", "motion.duration_s"),
                      ("carrying_angle", "model.carrying_angle_deg"),
                      ("degenerate", "motion.kind"),
                      ("long_recordings", "motion.duration_s"),
                      ("loose_mount", "mounting.s2.loose_deg")):
        t = trials(name)
        if t:
            print(f"**{name}**\n\n{table(t, key, PLAIN)}\n")
    t = trials("hinge")
    if t:
        cols = [("identifiable", "identifiable", None), ("answered as a hinge", "hinge", None),
                ("axis err [deg]", "axis_err", None), ("delta RMS [deg]", "delta_rms_deg", None),
                ("FE (hinge) RMS [deg]", "fe_rms_deg", None), ("PS RMS [deg]", "ps_rms_deg", None)]
        print(f"**hinge**\n\n{table(t, 'motion.kind', cols)}\n")
    for name, row_key in (("soft_mount", "mounting.s1.loose_deg"),
                          ("soft_pad", "mounting.s1.pad.drive_rad_s2_sqrthz")):
        t = trials(name)
        if t:
            print(f"**{name}**\n\n{lowpass_table(t, row_key)}\n")
    t = trials("soft_tissue")
    if t:
        for r in t:
            r["s1/s2 deg"] = f"{r['mounting.s1.soft_tissue_deg']}/{r['mounting.s2.soft_tissue_deg']}"
        print(f"**soft_tissue**\n\n{table(t, 's1/s2 deg', PLAIN)}\n")
    t = trials("bad_input")
    if t:
        for r in t:
            r["case"] = (f"{r['sensors.orientation.quat_order']}, spike "
                         f"{r['sensors.artifacts.spike_rad_s']} rad/s, despike "
                         f"{r['estimator.despike']}")
        print(f"**bad_input**\n\n{table(t, 'case', PLAIN)}\n")
    t = trials("artifacts")
    if t:
        for r in t:
            r["spikes/s, dropouts/s"] = (f"{r['sensors.artifacts.spikes_per_s']}, "
                                         f"{r['sensors.artifacts.dropouts_per_s']}")
        cols = [(f"axis err, {l}", "axis_err", l) for l in ("none", "huber", "cauchy")]
        cols += [(f"FE RMS, {l}", "fe_rms_deg", l) for l in ("none", "cauchy")]
        print(f"**artifacts**\n\n{table(t, 'spikes/s, dropouts/s', cols, 'estimator.loss')}\n")
    # orientation sources: each metric per source
    def by_source(t, row_key, sources, metrics, split_key="sensors.orientation.source"):
        cols = [(f"{h}, {src}", m, src) for h, m in metrics for src in sources]
        return table(t, row_key, cols, split_key)
    t = trials("fusion_sources")
    if t:
        for r in t:
            r["motion"] = f"{r['motion.kind']} {r['motion.speed']}"
        print("**fusion_sources**\n\n" + by_source(
            t, "motion", ("injected", "fusion6d", "fusion9d"),
            (("axis err", "axis_err"), ("FE RMS", "fe_rms_deg"), ("PS RMS", "ps_rms_deg"))) + "\n")
    t = trials("wander_noise")
    if t:
        # without wander the gyro heading is not taken out: its rows with auto equal off's
        t = [r for r in t if r["heading.s2.amplitude_deg"] != "0" or
             r.get("estimator.gyro_heading", "off") == "off"]
        for r in t:
            r["case"] = ("0 deg" if r["heading.s2.amplitude_deg"] == "0" else
                         f"120 deg {r.get('estimator.gyro_heading', 'off')}")
        cols = [(f"{h}, {v}", m, v) for h, m in (("delta RMS", "delta_rms_deg"),
                                                ("FE RMS", "fe_rms_deg"),
                                                ("PS RMS", "ps_rms_deg"))
                for v in ("0 deg", "120 deg off", "120 deg auto")]
        print("**wander_noise**\n\n" + table(t, "sensors.gyro.noise_density_rad_s_sqrthz", cols,
                                               "case") + "\n")
    t = trials("gaps")
    if t:
        # without gaps the gap length is moot: one of its three identical rows stands for all
        t = [r for r in t if float(r["sensors.artifacts.gaps_per_s"]) > 0 or
             r["sensors.artifacts.gap_s"] == "0.05"]
        for r in t:
            r["gaps"] = ("none" if float(r["sensors.artifacts.gaps_per_s"]) == 0 else
                         f"{r['sensors.artifacts.gaps_per_s']}/s of {r['sensors.artifacts.gap_s']} s")
        cols = [(f"{h}, {f}", m, f) for h, m in (("identifiable", "identifiable"),
                                                 ("axis err", "axis_err"),
                                                 ("FE RMS", "fe_rms_deg"),
                                                 ("PS RMS", "ps_rms_deg"))
                for f in ("file", "6d")]
        print("**gaps**\n\n" + table(t, "gaps", cols, "estimator.fusion") + "\n")
    t = trials("magnetic_distance")
    if t:
        print("**magnetic_distance**\n\n" + by_source(
            t, "magnetic.shift_z_m", ("fusion6d", "fusion9d"),
            (("axis err", "axis_err"), ("delta RMS", "delta_rms_deg"), ("FE RMS", "fe_rms_deg"))) + "\n")
    t = trials("magnetic_strength")
    if t:
        for r in t:
            r["orientations, model"] = (f"{r['sensors.orientation.source']}, "
                                        f"{r['estimator.heading_model']}")
        cols = [(f"{h}, x{v}", m, v) for h, m in (("delta RMS", "delta_rms_deg"),
                                                  ("FE RMS", "fe_rms_deg"))
                for v in ("0", "1", "4", "8")]
        print("**magnetic_strength**\n\n" +
              table(t, "orientations, model", cols, "magnetic.scale") + "\n")

    t = trials("magnetic_real_lab")
    if t:
        for r in t:
            r["gyro heading, model"] = (f"{r['estimator.gyro_heading']}, "
                                        f"{r['estimator.heading_model']}")
        cols = [(h, m, None) for h, m in (("identifiable", "identifiable"),
                                          ("axis err", "axis_err"),
                                          ("delta RMS", "delta_rms_deg"),
                                          ("FE RMS", "fe_rms_deg"),
                                          ("PS RMS", "ps_rms_deg"))]
        print("**magnetic_real_lab**\n\n" + table(t, "gyro heading, model", cols) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: readme_tables.py SWEEPS_DIR (one folder per sweep, each with trials.csv)")
    main(sys.argv[1])
