"""elbowcal: automatic anatomical calibration of IMU-based elbow angles (Laidig, Mueller, Seel 2017).

The CLI's library, with numpy arrays in and out. Conventions as in the README: quaternions are
Hamilton [w, x, y, z], sensor to that sensor's earth frame (v_E = q v_S q^-1), z up; the heading
offset is q_E1S2 = Rz(delta) q_E2S2.

    import elbowcal
    rec = elbowcal.read_recording("trial.csv")          # dict: t, gyr1, gyr2, quat1, quat2, ...
    res = elbowcal.calibrate(rec, heading_model="auto")  # dict: result.json's keys + "angles"
    if res["identifiable"]:
        fe = res["angles"]["fe_deg"]
    rec, truth = elbowcal.simulate("scenarios/paper.yaml", seed=3)

Bad input raises ValueError with the CLI's one-line message. A recording the data cannot support
is not an error: the result has identifiable False, the reason, and angles None (the CLI's exit 3).
"""
import json

import numpy as np

from . import _elbowcal

__all__ = ["read_recording", "calibrate", "simulate", "OnlineCalibrator"]

_RECORDING_KEYS = ("t", "gyr1", "gyr2", "quat1", "quat2", "acc1", "acc2", "mag1", "mag2",
                   "fe_deg", "carrying_deg", "ps_deg")


def read_recording(path, format=None, sensors=None, columns=None, quat_order="wxyz",
                   quat_kind="active", frame="enu", time_scale=1.0, gyro_unit="rad/s",
                   acc_unit="m/s2", drop_glitches=False):
    """A recording file as a dict of numpy arrays.

    path: a file, or a pair [sensor 1, sensor 2] of Xsens MT Manager or RepoIMU exports.
    format: elbowcal, sto, xsens, repoimu or generic (default: by extension, generic when
    columns are given). sensors: the two IMU columns of a .sto. columns: {elbowcal_name:
    file_column} of a generic CSV. quat_order, quat_kind, frame, time_scale, gyro_unit
    ("rad/s", "deg/s"), acc_unit ("m/s2", "g"), drop_glitches (drop repeated time stamps and
    non-unit quaternion rows of a RepoIMU export or a generic CSV): as the CLI's --quat-order,
    --quat-kind, --frame, --time-scale, --gyro-unit, --acc-unit, --drop-glitches. Returns t
    (N,), gyr1, gyr2 (N, 3) and, when present, quat1, quat2 (N, 4, w x y z), acc1, acc2, mag1,
    mag2 (N, 3), fe_deg, carrying_deg, ps_deg (N,).
    """
    paths = [str(p) for p in path] if isinstance(path, (list, tuple)) else [str(path)]
    return _elbowcal.read_recording(paths, format or "", list(sensors or []), dict(columns or {}),
                                    _text("quat_order", quat_order), _text("quat_kind", quat_kind),
                                    _text("frame", frame), _number("time_scale", time_scale),
                                    _text("gyro_unit", gyro_unit), _text("acc_unit", acc_unit),
                                    _flag("drop_glitches", drop_glitches))


def _number(name, value):
    """value as a float; ValueError naming the option for anything but a real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    return float(value)


def _flag(name, value):
    """value as a bool; ValueError naming the option for anything but True or False."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


def _text(name, value):
    if not isinstance(value, str):
        raise ValueError(f"{name}: expected a string, got {value!r}")
    return value


def _integer(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected a whole number, got {value!r}")
    return int(value)


_DEFAULT = object()  # an option given as None where None means its default


def _lowpass(name, value):
    return value if isinstance(value, str) else repr(_number(name, value))


def _range(name, value):
    return _DEFAULT if value is None else tuple(_number(name, x) for x in value)


def _time_or_first(name, value):
    return float("nan") if value is None else _number(name, value)


def _text_or_default(name, value):
    return "" if value is None else _text(name, value)


def _positive(name, value):
    value = _number(name, value)
    if not value > 0:
        raise ValueError(f"{name}: must be positive, got {value!r}")
    return value


# each keyword: how its value is checked and how it sets the options (_elbowcal.Options, the C++
# PipelineParams, whose properties are named as these keywords and the CLI's flags)
_OPTIONS = {
    "solver": _text, "window": _positive, "step": _positive, "heading_model": _text,
    "gyro_heading": _text, "gyro_lowpass": _lowpass, "joint": _text, "knots": _positive,
    "loss": _text, "loss_scale": _positive, "carrying_range": _range,
    "max_axis_spread": _positive,
    "despike": _flag, "reference": _flag, "fusion": _text_or_default, "zero_at": _time_or_first,
}
_SETTERS = {"gyro_lowpass": "set_gyro_lowpass", "knots": "set_knots",
            "carrying_range": "set_carrying_range", "fusion": "set_fusion"}


def _options(**options):
    """The options given over the C++ defaults (PipelineParams: the CLI's), and sensor2_lag."""
    o = _elbowcal.Options()
    lag = _number("sensor2_lag", options.pop("sensor2_lag", 0.0))
    for name, value in options.items():
        if name not in _OPTIONS:
            accepted = ", ".join(sorted([*_OPTIONS, "sensor2_lag"]))
            raise ValueError(f"unknown option {name!r} (accepted: {accepted})")
        value = _OPTIONS[name](name, value)
        if value is _DEFAULT:
            continue
        if name in _SETTERS:
            setter = getattr(o, _SETTERS[name])
            setter(*value) if isinstance(value, tuple) else setter(value)
        else:
            setattr(o, name, value)
    if o.step > o.window:
        raise ValueError("step: must be at most the window")
    return o, lag


def calibrate(recording=None, **kwargs):
    """Calibrate a recording: the CLI's `elbowcal calibrate`, with the same numbers.

    recording: a dict as read_recording returns, or the arrays as keyword arguments t, gyr1,
    gyr2, quat1, quat2 (and acc1, acc2, mag1, mag2, fe_deg, carrying_deg, ps_deg). Options, as
    the CLI's flags: solver ("gn", "ceres"), window, step [s], heading_model ("linear", "pwl",
    "spline", "smoother", "auto"), gyro_heading ("off", "on", "auto"), gyro_lowpass ("off",
    "auto" or a cut-off in Hz: the constraint's gyros low-passed for soft mounts), joint ("elbow",
    "hinge", "auto": the 1-DoF hinge model where only one hinge moves), knots [s], loss ("none", "huber", "cauchy"), loss_scale
    [rad/s], carrying_range ((min, max) deg), max_axis_spread [deg], despike, reference (use the
    reference angles), fusion ("file", "6d", "9d"), zero_at (the time [s] whose reference angles
    set the zero point; default the first sample), sensor2_lag (sensor 2's samples this much
    late [s], whole samples: each of sensor 1's paired with sensor 2's that much later; the
    CLI's --sensor2-lag). Returns result.json's keys as a dict, and
    "angles": a dict of arrays t, fe_deg, carrying_deg, ps_deg, delta_deg (None when
    identifiable is False).
    """
    rec = dict(recording or {})
    for key in _RECORDING_KEYS:
        if key in kwargs:
            rec[key] = kwargs.pop(key)
    unknown = set(kwargs) - set(_OPTIONS) - {"sensor2_lag"}
    if unknown:
        raise ValueError(f"calibrate: unknown option(s) {', '.join(sorted(unknown))}")
    options, sensor2_lag_s = _options(**kwargs)
    text, angles = _elbowcal.calibrate(rec, options, sensor2_lag_s)
    result = json.loads(text)
    result["angles"] = angles
    return result


def simulate(scenario=None, seed=None):
    """Simulate a trial: (recording, truth), each a dict of numpy arrays (and scalars).

    scenario: None (the built-in default), a path to a scenario YAML, or a dict of a scenario tree
    (the YAML's structure, e.g. {"motion": {"kind": "drinking"}}). seed: overrides its seed.
    The truth has the keys of the CLI's truth JSON (README), lists as numpy arrays.
    """
    path, text = "", ""
    if isinstance(scenario, dict):
        text = json.dumps(scenario)
    elif scenario is not None:
        path = str(scenario)
    rec, truth_json = _elbowcal.simulate(path, text, None if seed is None else _integer("seed", seed))
    truth = json.loads(truth_json)
    for key, value in truth.items():
        if isinstance(value, list):
            truth[key] = np.asarray(value, dtype=float)
    return rec, truth


class OnlineCalibrator:
    """Streaming calibration (the CLI's --online): push samples one at a time.

    window_s, update_s: the sliding window and the refit interval [s]. fusion: "file" (push
    quat1, quat2) or "6d" / "9d" (push acc1, acc2 and for 9d mag1, mag2; the calibrator runs its
    own orientation filters), which needs sample_time_s. axes_memory_s: the time constant over
    which ready windows' axes are combined (0: each window's own axes). Options of calibrate()
    that concern the calibration (solver, loss, loss_scale, carrying_range) apply.
    """

    def __init__(self, window_s=8.0, update_s=0.5, fusion="file", sample_time_s=0.0,
                 max_rate_hz=1000.0, axes_memory_s=60.0, **options):
        window_s, update_s = _number("window_s", window_s), _number("update_s", update_s)
        axes_memory_s = _number("axes_memory_s", axes_memory_s)
        if not axes_memory_s >= 0:
            raise ValueError(f"axes_memory_s: expected a time constant >= 0 s, got {axes_memory_s!r}")
        sample_time_s = _number("sample_time_s", sample_time_s)
        max_rate_hz = _number("max_rate_hz", max_rate_hz)
        # (the window is buffered: at max_rate_hz a window of an hour holds 3.6 million samples)
        if not 0 < window_s <= 3600:
            raise ValueError(f"window_s: expected a window in (0, 3600] s, got {window_s!r}")
        self._impl = _elbowcal.OnlineCalibrator(window_s, update_s, _text("fusion", fusion),
                                                sample_time_s, max_rate_hz, axes_memory_s,
                                                _options(**options)[0])

    def push(self, t, gyr1, gyr2, quat1=None, quat2=None, acc1=None, acc2=None, mag1=None,
             mag2=None, fe_deg=None, carrying_deg=None, ps_deg=None):
        """One sample; returns the current estimate (see `estimate`)."""
        def arr(a):
            try:
                return None if a is None else np.asarray(a, dtype=float).ravel()
            except (TypeError, ValueError):
                raise ValueError(f"push: expected arrays of numbers, got {a!r}") from None
        return self._impl.push(_number("t", t), arr(gyr1), arr(gyr2), arr(quat1), arr(quat2), arr(acc1),
                               arr(acc2), arr(mag1), arr(mag2), fe_deg, carrying_deg, ps_deg)

    @property
    def estimate(self):
        """ready, identifiable, sensors_exchanged, reference_reason (the window's reference angles
        name a mistake: the exchange, radians, a clock offset; "" if none), axis_spread_deg,
        updated, axes_windows and axes_se_deg (the ready windows the axes combine, their standard
        error), j1, j2, delta_deg, fe_deg, carrying_deg, ps_deg, zeroed_from_reference of the last
        push."""
        return self._impl.estimate

    @property
    def buffered(self):
        return self._impl.buffered

    @property
    def updates(self):
        return self._impl.updates

    def reset(self):
        """Back to a fresh calibrator."""
        self._impl.reset()
