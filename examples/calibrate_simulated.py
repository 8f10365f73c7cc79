#!/usr/bin/env python3
"""elbowcal from Python: simulate a trial in the magnetic lab, calibrate it from its raw signals with
6D and 9D fusion, and compare the elbow angles with the truth.

    PYTHONPATH=build/python /usr/bin/python3 examples/calibrate_simulated.py
"""
import os

import numpy as np

import elbowcal

here = os.path.dirname(os.path.abspath(__file__))
recording, truth = elbowcal.simulate(os.path.join(here, "..", "scenarios", "magnetic_lab.yaml"),
                                     seed=7)
raw = {k: v for k, v in recording.items() if not k.startswith("quat")}  # gyro, acc, mag only
print(f"{len(raw['t'])} samples, {raw['t'][-1]:.1f} s; emergent relative heading "
      f"{truth['delta_deg'].min():.1f} to {truth['delta_deg'].max():.1f} deg")
for fusion in ("6d", "9d"):
    result = elbowcal.calibrate(raw, fusion=fusion)
    if not result["identifiable"]:
        print(f"{fusion}: refused: {result['reason']}")
        continue
    fe_error = result["angles"]["fe_deg"] - truth["fe_deg"]
    ps_error = result["angles"]["ps_deg"] - truth["ps_deg"]
    j1_error = np.degrees(np.arccos(min(1.0, abs(np.dot(result["j1"], truth["j1"])))))
    print(f"{fusion}: j1 error {j1_error:.2f} deg, carrying {result['carrying_angle_deg']:.1f} deg, "
          f"FE RMS {np.sqrt(np.mean(fe_error ** 2)):.2f} deg, PS RMS "
          f"{np.sqrt(np.mean(ps_error ** 2)):.2f} deg ({result['heading_model']})")
