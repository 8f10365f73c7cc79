"""The Python module against the CLI and the simulator's truth (run by ctest: python_test)."""
import csv
import json
import os
import subprocess

import numpy as np
import pytest

import elbowcal

BIN = os.environ.get("ELBOWCAL_BIN", "elbowcal")
SRC = os.environ.get("ELBOWCAL_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
TIMING_KEYS = {"solve_ms"}


def axis_error_deg(a, b):
    c = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return np.degrees(np.arccos(min(1.0, c)))


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    rec, truth = str(d / "rec.csv"), str(d / "truth.json")
    subprocess.run([BIN, "simulate", "--seed", "4", "--out", rec, "--truth", truth], check=True,
                   capture_output=True)
    return d, rec, truth


def test_calibrate_gives_the_clis_numbers_to_the_last_bit(simulated):
    d, rec, _ = simulated
    out, angles = str(d / "r.json"), str(d / "a.csv")
    subprocess.run([BIN, "calibrate", rec, "--out", out, "--angles", angles], check=True,
                   capture_output=True)
    cli = json.load(open(out))
    py = elbowcal.calibrate(elbowcal.read_recording(rec))
    assert set(cli) == set(py) - {"angles"}
    for key in cli:
        if key not in TIMING_KEYS:
            assert py[key] == cli[key], key
    with open(angles) as f:
        rows = list(csv.DictReader(f))
    for name in ("t", "fe_deg", "carrying_deg", "ps_deg", "delta_deg"):
        column = np.array([float(r[name]) for r in rows])
        assert np.array_equal(column, py["angles"][name]), name


def test_options_reach_the_pipeline_as_the_flags_do(simulated):
    d, rec, _ = simulated
    out = str(d / "lin.json")
    subprocess.run([BIN, "calibrate", rec, "--out", out, "--heading-model", "linear", "--solver",
                    "ceres"], check=True, capture_output=True)
    cli = json.load(open(out))
    py = elbowcal.calibrate(elbowcal.read_recording(rec), heading_model="linear", solver="ceres")
    assert py["heading_model"] == cli["heading_model"]
    assert py["j1"] == cli["j1"] and py["j2"] == cli["j2"]
    # the zero point at a chosen time: there the angles equal the reference
    r = elbowcal.read_recording(rec)
    z = elbowcal.calibrate(r, zero_at=5.0)
    k = int(np.argmin(np.abs(z["angles"]["t"] - 5.0)))
    assert z["zero_point"].startswith("reference angles at t = 5.0")
    assert abs(z["angles"]["fe_deg"][k] - r["fe_deg"][k]) < 1e-6
    with pytest.raises(ValueError, match="zero_at"):
        elbowcal.calibrate(r, zero_at=1e6)


def test_gyro_heading_option_as_the_flag():
    rec, truth = elbowcal.simulate({"motion": {"kind": "random", "duration_s": 30, "rate_hz": 40},
                                    "heading": {"preset": "", "s2": {"kind": "wander",
                                                                     "amplitude_deg": 120}}},
                                   seed=1)
    on = elbowcal.calibrate(rec)
    off = elbowcal.calibrate(rec, gyro_heading="off")
    assert on["gyro_heading"] is True and off["gyro_heading"] is False
    # the reported delta(t) is of the given orientations either way: against the truth's
    err = np.angle(np.exp(1j * np.radians(on["angles"]["delta_deg"] - truth["delta_deg"])))
    assert np.degrees(np.sqrt(np.mean(err ** 2))) < 1.0
    with pytest.raises(ValueError, match="gyro heading"):
        elbowcal.calibrate(rec, gyro_heading="yes")


def test_gyro_lowpass_option_as_the_flag():
    # the upper-arm sensor wobbling on a soft mount: refused with the gyros as recorded, answered
    # with the default low-pass, whose cut-off and the candidates tried are in the result
    scenario = {"motion": {"kind": "random", "duration_s": 60, "rate_hz": 40},
                "mounting": {"s1": {"loose_deg": 3, "loose_bandwidth_hz": 10}}}
    rec, _ = elbowcal.simulate(scenario, seed=2)
    off = elbowcal.calibrate(rec, gyro_lowpass="off")
    assert off["identifiable"] is False and off["gyro_lowpass_hz"] == 0
    auto = elbowcal.calibrate(rec)
    assert auto["identifiable"] is True and auto["gyro_lowpass_hz"] > 0
    assert [t["cutoff_hz"] for t in auto["gyro_lowpass_tried"]][0] == 0
    fixed = elbowcal.calibrate(rec, gyro_lowpass=4)
    assert fixed["gyro_lowpass_hz"] == 4
    with pytest.raises(ValueError, match="gyro low-pass"):
        elbowcal.calibrate(rec, gyro_lowpass="strong")


def test_arrays_as_keywords_equal_the_dict(simulated):
    _, rec, _ = simulated
    r = elbowcal.read_recording(rec)
    a = elbowcal.calibrate(r, heading_model="linear")
    b = elbowcal.calibrate(heading_model="linear", **r)
    assert a["j1"] == b["j1"]


def test_simulate_returns_recording_and_truth():
    rec, truth = elbowcal.simulate({"motion": {"kind": "drinking", "speed": "fast"}}, seed=2)
    assert rec["gyr1"].shape == (len(rec["t"]), 3) and rec["quat1"].shape[1] == 4
    assert truth["fe_deg"].shape == rec["t"].shape
    res = elbowcal.calibrate(rec)
    assert res["identifiable"]
    assert axis_error_deg(res["j1"], truth["j1"]) < 2.0
    assert axis_error_deg(res["j2"], truth["j2"]) < 2.0
    fe_err = res["angles"]["fe_deg"] - truth["fe_deg"]
    assert np.sqrt(np.mean((fe_err - fe_err.mean()) ** 2)) < 2.0


def test_raw_signals_are_fused():
    rec, truth = elbowcal.simulate(os.path.join(SRC, "scenarios", "magnetic_lab.yaml"))
    raw = {k: v for k, v in rec.items() if not k.startswith("quat")}
    res = elbowcal.calibrate(raw, fusion="9d")
    assert res["orientation_source"] == "9d" and res["identifiable"]
    assert axis_error_deg(res["j1"], truth["j1"]) < 3.0


def test_occluded_reference_angles_are_nan():
    rec, truth = elbowcal.simulate({"motion": {"kind": "drinking", "speed": "fast"}}, seed=2)
    for name in ("fe_deg", "carrying_deg", "ps_deg"):
        rec[name] = rec[name].copy()
        rec[name][:20] = np.nan  # the markers occluded over the first 20 samples
    res = elbowcal.calibrate(rec)
    assert res["identifiable"] and res["reference_missing"] == 20
    assert res["zero_point"].startswith("reference angles at t = %.2f" % rec["t"][20])
    fe_err = res["angles"]["fe_deg"] - truth["fe_deg"]
    assert np.sqrt(np.mean(fe_err ** 2)) < 2.0


def test_a_refused_recording_says_so():
    rec, _ = elbowcal.simulate({"motion": {"kind": "fe_only"}})
    res = elbowcal.calibrate(rec)
    assert res["identifiable"] is False
    assert res["reason"]
    assert res["angles"] is None


def test_bad_input_raises_the_clis_message(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,gyr1_x\n0,1\n")
    cli = subprocess.run([BIN, "calibrate", str(bad), "--out", str(tmp_path / "x.json")],
                         capture_output=True, text=True)
    assert cli.returncode == 2
    with pytest.raises(ValueError) as e:
        elbowcal.read_recording(str(bad))
    assert cli.stderr.strip() == "elbowcal: error: " + str(e.value)
    with pytest.raises(ValueError, match="motion.kind"):
        elbowcal.simulate({"motion": {"kind": "juggling"}})
    with pytest.raises(ValueError, match="unknown option"):
        elbowcal.calibrate(t=np.zeros(3), heading="linear")
    r, _ = elbowcal.simulate()
    r["gyr1"] = r["gyr1"][:, :2]
    with pytest.raises(ValueError, match="gyr1"):
        elbowcal.calibrate(r)
    r, _ = elbowcal.simulate()
    r["gyr2"][5, 1] = np.nan
    with pytest.raises(ValueError, match=r"<arrays>:6: column 'gyr2_y': value is not finite"):
        elbowcal.calibrate(r)


def test_online_calibrator_converges_and_resets():
    rec, truth = elbowcal.simulate({"motion": {"kind": "random", "duration_s": 20}})
    cal = elbowcal.OnlineCalibrator()
    for k in range(len(rec["t"])):
        est = cal.push(rec["t"][k], rec["gyr1"][k], rec["gyr2"][k], rec["quat1"][k],
                       rec["quat2"][k])
    assert est["ready"]
    assert axis_error_deg(est["j1"], truth["j1"]) < 2.0
    assert 0 < est["axis_spread_deg"] < 1.0  # the window's jackknife spread, rigid mounts
    # the angles' stated uncertainty on the window, as offline's: a fraction of a degree here
    assert 0 < est["fe_uncertainty_deg"] < 2.0 and 0 < est["ps_uncertainty_deg"] < 2.0
    assert est["sensors_exchanged"] is False
    # the axes combined over the ready windows so far, their standard error below one window's
    assert est["axes_windows"] > 10 and 0 < est["axes_se_deg"] < est["axis_spread_deg"]
    own = elbowcal.OnlineCalibrator(axes_memory_s=0)
    for k in range(len(rec["t"])):
        e = own.push(rec["t"][k], rec["gyr1"][k], rec["gyr2"][k], rec["quat1"][k], rec["quat2"][k])
    assert e["ready"] and e["axes_windows"] == 0
    with pytest.raises(ValueError, match="axes_memory_s"):
        elbowcal.OnlineCalibrator(axes_memory_s=-1)
    # the default scenario's 80 deg drift is injected into the orientations only: the gyro
    # heading takes it out (to within the gyros' bias drift), and delta_deg is the whole offset
    drift = truth["delta_deg"][-1] - truth["delta_deg"][0]
    assert abs(est["gyro_heading_deg"] - drift) < 10.0
    assert abs(est["delta_deg"] - truth["delta_deg"][-1]) < 2.0
    assert cal.updates > 0
    cal.reset()
    assert cal.buffered == 0 and cal.updates == 0 and not cal.estimate["ready"]
    with pytest.raises(ValueError, match="quat1"):
        cal.push(0.0, [0, 0, 0], [0, 0, 0])


def test_read_recording_of_other_formats(tmp_path, simulated):
    _, rec, _ = simulated
    r = elbowcal.read_recording(rec)
    # a generic CSV with its own names, time in ms
    path = tmp_path / "other.csv"
    names = ["time_ms"] + [f"g{s}{a}" for s in "12" for a in "xyz"] + \
            [f"q{s}{c}" for s in "12" for c in "wxyz"]
    data = np.column_stack([r["t"] * 1000, r["gyr1"], r["gyr2"], r["quat1"], r["quat2"]])
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in data:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    mapping = {"t": "time_ms"}
    mapping.update({f"gyr{s}_{a}": f"g{s}{a}" for s in "12" for a in "xyz"})
    mapping.update({f"quat{s}_{c}": f"q{s}{c}" for s in "12" for c in "wxyz"})
    g = elbowcal.read_recording(str(path), columns=mapping, time_scale=1e-3)
    assert np.allclose(g["t"], r["t"], atol=1e-12)
    assert np.array_equal(g["gyr2"], r["gyr2"])
    # the same file in deg/s, with the logger's repeat of one row: refused as the CLI refuses
    # it, and read with the CLI's --gyro-unit and --drop-glitches as keywords
    deg = data.copy()
    deg[:, 1:7] = np.degrees(deg[:, 1:7])
    deg = np.insert(deg, 10, deg[9], axis=0)
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in deg:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    with pytest.raises(ValueError, match="drop_glitches=True"):
        elbowcal.read_recording(str(path), columns=mapping, time_scale=1e-3, gyro_unit="deg/s")
    g = elbowcal.read_recording(str(path), columns=mapping, time_scale=1e-3, gyro_unit="deg/s",
                                drop_glitches=True)
    assert len(g["t"]) == len(r["t"])
    assert np.allclose(g["gyr2"], r["gyr2"], atol=1e-9)
    # options the format does not take are named, as the CLI's flags are
    with pytest.raises(ValueError, match="drop_glitches"):
        elbowcal.read_recording(rec, drop_glitches=True)
    with pytest.raises(ValueError, match="gyro_unit"):
        elbowcal.read_recording(rec, gyro_unit="deg/s")
    with pytest.raises(ValueError, match="gyro_unit: .*rad/s"):
        elbowcal.read_recording(str(path), columns=mapping, gyro_unit="rpm")


def push_all(cal, rec, first="1", second="2", reference=lambda deg: deg):
    """Every sample of rec through cal, sensor `first`'s signals as sensor 1's and the reference
    angles through `reference`; returns how many estimates were ready, and the last one."""
    ready = 0
    for k in range(len(rec["t"])):
        est = cal.push(rec["t"][k], rec["gyr" + first][k], rec["gyr" + second][k],
                       rec["quat" + first][k], rec["quat" + second][k],
                       fe_deg=reference(rec["fe_deg"][k]),
                       carrying_deg=reference(rec["carrying_deg"][k]),
                       ps_deg=reference(rec["ps_deg"][k]))
        ready += est["ready"]
    return ready, est


def test_online_names_exchanged_sensors():
    # the forearm's signals as sensor 1's, with reference angles: never ready, and the estimate
    # says why (before, the estimate was ready with FE 37 deg RMS off)
    rec, _ = elbowcal.simulate({})
    ready, est = push_all(elbowcal.OnlineCalibrator(), rec, first="2", second="1")
    assert ready == 0
    assert est["sensors_exchanged"] is True
    assert "two sensors exchanged" in est["reference_reason"]


def test_online_names_reference_angles_in_radians():
    # reference angles in radians where degrees are read: never ready, the reason names them
    rec, _ = elbowcal.simulate({})
    cal = elbowcal.OnlineCalibrator()
    ready, est = push_all(cal, rec, reference=np.radians)
    assert ready == 0
    assert est["sensors_exchanged"] is False
    assert "look like radians" in est["reference_reason"]
    cal.reset()
    assert cal.estimate["reference_reason"] == ""


def test_sensors_offset_in_time_are_named_and_paired():
    # sensor 2's samples two rows (20 ms) late: refused naming the offset; sensor2_lag pairs them
    rec, _ = elbowcal.simulate({})
    late = dict(rec)
    for key in ("gyr2", "quat2"):
        late[key] = np.concatenate([rec[key][:2], rec[key][:-2]])
    res = elbowcal.calibrate(late)
    assert res["identifiable"] is False and "offset in time" in res["reason"]
    fixed = elbowcal.calibrate(late, sensor2_lag=0.02)
    assert fixed["identifiable"]
    assert len(fixed["angles"]["t"]) == len(rec["t"]) - 2
    with pytest.raises(ValueError, match="sensor2_lag"):
        elbowcal.calibrate(late, sensor2_lag=0.015)


def test_online_refuses_a_bad_sample_and_goes_on():
    # a NaN gyro sample raises ValueError naming it; the stream goes on as if it had not come
    rec, _ = elbowcal.simulate({})
    cal = elbowcal.OnlineCalibrator()
    for k in range(len(rec["t"])):
        if k == 600:
            bad = np.array(rec["gyr1"][k])
            bad[0] = np.nan
            with pytest.raises(ValueError, match="online sample 600: gyr1"):
                cal.push(rec["t"][k], bad, rec["gyr2"][k], rec["quat1"][k], rec["quat2"][k])
        est = cal.push(rec["t"][k], rec["gyr1"][k], rec["gyr2"][k], rec["quat1"][k],
                       rec["quat2"][k])
        if est["ready"]:
            assert np.isfinite(est["fe_deg"])
    assert est["ready"]


def test_flexion_with_the_shoulder_moving_is_answered_as_a_hinge():
    rec, truth = elbowcal.simulate({"motion": {"kind": "fe_shoulder", "duration_s": 20}})
    res = elbowcal.calibrate(rec)
    assert res["joint_model"] == "hinge"
    assert "j2" not in res and len(res["j1_in_s2"]) == 3
    elbow = elbowcal.calibrate(rec, joint="elbow")
    assert elbow["identifiable"] is False


def test_option_types_are_checked(simulated):
    rec = elbowcal.read_recording(simulated[1])
    # ("no" despiked before: any non-empty string is true; 1.5 ran as seed 1)
    for bad in ({"despike": "no"}, {"window": "4"}, {"reference": 1}, {"loss": 3},
                {"max_axis_spread": None}, {"knots": 0}, {"step": 5}, {"carrying_range": (30, 20)}):
        with pytest.raises(ValueError, match=list(bad)[0]):
            elbowcal.calibrate(rec, **bad)
    with pytest.raises(ValueError, match="seed"):
        elbowcal.simulate(None, seed=1.5)
    with pytest.raises(ValueError, match="window_s"):
        elbowcal.OnlineCalibrator(window_s=1e9)


def test_online_without_reference_has_the_offline_signs():
    # push without reference angles: the common sign by the offline rule (a hanging upper arm) on
    # every sample so far, so the stream ends with calibrate's signs (it had ended reversed)
    rec, _ = elbowcal.simulate()
    offline = elbowcal.calibrate(rec, reference=False)
    cal = elbowcal.OnlineCalibrator()
    for k in range(len(rec["t"])):
        est = cal.push(rec["t"][k], rec["gyr1"][k], rec["gyr2"][k], rec["quat1"][k],
                       rec["quat2"][k])
    assert est["ready"] and not est["zeroed_from_reference"]
    assert np.dot(est["j1"], offline["j1"]) > 0.99
    assert np.dot(est["j2"], offline["j2"]) > 0.99


def test_the_options_defaults_are_the_clis():
    # the keywords set the C++ options (PipelineParams) the CLI's flags set, over its defaults
    o = elbowcal._elbowcal.Options()
    assert (o.solver, o.heading_model, o.gyro_heading, o.joint, o.loss) == \
        ("gn", "auto", "auto", "auto", "none")
    assert o.reference and o.despike and o.window == 4.0 and o.step == 0.25
    o.loss = "huber"
    assert o.loss == "huber"
    with pytest.raises(ValueError, match="unknown heading model 'seed'"):
        o.heading_model = "seed"


def test_the_references_clock_is_stated():
    # the simulator's reference angles on the IMUs' clock, then 30 ms late
    rec, _ = elbowcal.simulate({})
    on_time = elbowcal.calibrate(rec)
    assert abs(on_time["reference_clock"]["lag_s"]) < 0.002
    late = dict(rec)
    for key in ("fe_deg", "carrying_deg", "ps_deg"):
        late[key] = np.interp(rec["t"] - 0.03, rec["t"], rec[key])
    res = elbowcal.calibrate(late)
    assert abs(res["reference_clock"]["lag_s"] - 0.03) < 0.002
    assert res["reference_clock"]["spread_at_lag_deg"] < res["reference_clock"]["spread_at_zero_deg"]


def test_online_hinge():
    # flexion with the shoulder moving: the elbow has no answer, the hinge follows it online
    rec, truth = elbowcal.simulate({"motion": {"kind": "fe_shoulder", "duration_s": 20}})
    cal = elbowcal.OnlineCalibrator(joint="hinge")
    errors = []
    for k in range(len(rec["t"])):
        est = cal.push(rec["t"][k], rec["gyr1"][k], rec["gyr2"][k], rec["quat1"][k],
                       rec["quat2"][k], fe_deg=rec["fe_deg"][k], carrying_deg=rec["carrying_deg"][k],
                       ps_deg=rec["ps_deg"][k])
        if est["ready"]:
            assert est["joint_model"] == "hinge" and np.isnan(est["ps_deg"])
            errors.append(est["fe_deg"] - truth["fe_deg"][k])
    assert len(errors) > len(rec["t"]) / 2
    assert np.std(errors) < 1.0
