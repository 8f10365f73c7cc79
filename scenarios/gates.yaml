# Accuracy regression gates, run by ctest (elbowcal gate scenarios/gates.yaml, a few seconds).
# Each gate is a scenario (overrides on the built-in default), a few seeds, and bounds on the
# worst seed's trial metrics (README "Metrics"). Thresholds are 1.5 x the value measured when the
# gate was set, plus 0.1 deg, rounded up to 0.05 deg: tight enough that a real regression of the
# method fails, loose enough for harmless changes in rounding. Re-measure with
# `elbowcal gate scenarios/gates.yaml` (the worst column) when a change is meant to move them.
gates:
  - name: paper_worst_case
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.8, axis2_err_deg: 0.9, delta_rms_deg: 2.05, fe_rms_deg: 1.4, ps_rms_deg: 0.65, carrying_std_deg: 1.9}
    min: {identifiable: 1, converged: 1}
  - name: drinking_fast
    scenario: {motion: {kind: drinking, speed: fast}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.1, axis2_err_deg: 0.9, delta_rms_deg: 0.95, fe_rms_deg: 0.95, ps_rms_deg: 0.65, carrying_std_deg: 0.45}
    min: {identifiable: 1, converged: 1}
  - name: ceres_solver
    scenario: {estimator: {solver: ceres}}
    seeds: [1, 2]
    max: {axis1_err_deg: 0.8, axis2_err_deg: 0.9, fe_rms_deg: 1.4, ps_rms_deg: 0.65}
    min: {identifiable: 1, converged: 1}
  - name: offset_across_180
    scenario: {motion: {kind: random}, heading: {preset: "", s1: {kind: constant, offset_deg: 100}, s2: {kind: ramp, offset_deg: -75, rate_deg_s: 3}}}
    seeds: [1, 2]
    max: {axis1_err_deg: 0.45, axis2_err_deg: 0.15, delta_rms_deg: 0.35, fe_rms_deg: 0.55, ps_rms_deg: 0.65}
    min: {identifiable: 1}
  - name: slow_sinusoid
    scenario: {motion: {kind: pick_and_place, speed: slow}, heading: {preset: "", s2: {kind: sinusoid, amplitude_deg: 80, period_s: 120}}, estimator: {gyro_heading: off}}
    seeds: [1, 2]
    max: {axis1_err_deg: 0.5, axis2_err_deg: 0.45, delta_rms_deg: 2.0, fe_rms_deg: 1.15, ps_rms_deg: 0.85}
  - name: linear_model_worst_case
    scenario: {estimator: {heading_model: linear}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.6, axis2_err_deg: 0.5, delta_rms_deg: 1.3, fe_rms_deg: 0.7, ps_rms_deg: 0.65, carrying_std_deg: 1.1}
    min: {identifiable: 1, converged: 1}
  # heading_model auto: the smoother, not the spline (axes 0.7 instead of 0.4 deg)
  - name: spline_fast_sinusoid
    scenario: {motion: {speed: slow}, heading: {preset: "", s2: {kind: sinusoid, amplitude_deg: 80, period_s: 20}}, estimator: {gyro_heading: off}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.15, axis2_err_deg: 1.2, delta_rms_deg: 4.35, fe_rms_deg: 2.55, ps_rms_deg: 1.15}
    min: {identifiable: 1}
  - name: cauchy_with_gyro_spikes
    scenario: {sensors: {artifacts: {spikes_per_s: 0.5}}, estimator: {loss: cauchy}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.95, axis2_err_deg: 0.6, fe_rms_deg: 2.25, ps_rms_deg: 1.0}
    min: {identifiable: 1}
  - name: online_convergence
    scenario: {motion: {kind: random, duration_s: 20}, estimator: {online: true}}
    seeds: [1, 2]
    max: {online_convergence_s: 6.0}
  - name: fe_only_flagged
    scenario: {motion: {kind: fe_only}}
    seeds: [1, 2]
    max: {identifiable: 0}
  - name: ps_only_flagged
    scenario: {motion: {kind: ps_only}}
    seeds: [1, 2]
    max: {identifiable: 0}
  - name: shoulder_only_flagged
    scenario: {motion: {kind: shoulder_only}}
    seeds: [1, 2]
    max: {identifiable: 0}
  - name: too_short_flagged
    scenario: {motion: {kind: random, duration_s: 2}}
    seeds: [1]
    max: {identifiable: 0}
  # real recordings: what failed on data the project had never seen
  - name: long_recording_300s
    scenario: {motion: {kind: random, duration_s: 300, rate_hz: 50}, heading: {preset: "", s2: {kind: ramp, rate_deg_s: 0.2}}}
    seeds: [1]
    max: {axis1_err_deg: 0.15, axis2_err_deg: 0.1, fe_rms_deg: 0.55}
    min: {identifiable: 1}
  - name: two_heading_jumps
    scenario: {motion: {duration_s: 30}, heading: {preset: "", s2: {kind: jumps, jumps: 2, jump_min_deg: 30, jump_max_deg: 90, transition_s: 0.3}}, estimator: {gyro_heading: off}}
    seeds: [1, 3, 4]
    max: {axis1_err_deg: 1.1, axis2_err_deg: 1.3, fe_rms_deg: 1.75, ps_rms_deg: 1.85}
    min: {identifiable: 1}
  # the four above: the heading models alone (gyro_heading off); with the default the injected
  # heading is taken out before the model (the two below)
  - name: wandering_heading_40hz
    scenario: {motion: {kind: random, duration_s: 66, rate_hz: 40}, heading: {preset: "", s1: {kind: wander, amplitude_deg: 60}, s2: {kind: wander, amplitude_deg: 120}}, estimator: {gyro_heading: off}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.15, axis2_err_deg: 0.25, fe_rms_deg: 1.4, ps_rms_deg: 1.8}
    min: {identifiable: 1}
  - name: two_heading_jumps_gyro_heading
    scenario: {motion: {duration_s: 30}, heading: {preset: "", s2: {kind: jumps, jumps: 2, jump_min_deg: 30, jump_max_deg: 90, transition_s: 0.3}}}
    seeds: [1, 3, 4]
    max: {axis1_err_deg: 0.45, axis2_err_deg: 0.65, delta_rms_deg: 0.75, fe_rms_deg: 0.75, ps_rms_deg: 0.55}
    min: {identifiable: 1}
  - name: wandering_heading_gyro_heading
    scenario: {motion: {kind: random, duration_s: 66, rate_hz: 40}, heading: {preset: "", s1: {kind: wander, amplitude_deg: 60}, s2: {kind: wander, amplitude_deg: 120}}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.3, axis2_err_deg: 0.2, delta_rms_deg: 0.55, fe_rms_deg: 0.95, ps_rms_deg: 0.7}
    min: {identifiable: 1}
  - name: soft_tissue_40hz
    scenario: {motion: {kind: random, duration_s: 66, rate_hz: 40}, mounting: {s1: {soft_tissue_deg: 3}, s2: {soft_tissue_deg: 5}}}
    seeds: [1, 2]
    max: {axis1_err_deg: 3.3, axis2_err_deg: 8.2, fe_rms_deg: 2.6, ps_rms_deg: 3.8}
    min: {identifiable: 1}
  - name: one_30rad_s_spike
    scenario: {motion: {duration_s: 15}, sensors: {artifacts: {spike_at_s: 7.3, spike_rad_s: 30}}}
    seeds: [1, 2]
    max: {axis1_err_deg: 0.55, axis2_err_deg: 0.65}
    min: {identifiable: 1}
  - name: xyzw_quaternions_flagged
    scenario: {sensors: {orientation: {quat_order: xyzw}}}
    seeds: [1, 2]
    max: {identifiable: 0}
  - name: flexion_with_free_shoulder_flagged_by_the_elbow_model
    scenario: {motion: {kind: fe_shoulder}, estimator: {joint: elbow}}
    seeds: [1, 2]
    max: {identifiable: 0}
  # one hinge moving (sweeps/hinge.yaml): the default joint model answers with the hinge, its
  # angle as accurate as FE is on random motion (measured seeds 1-10: axis 0.02-0.29 deg, angle
  # RMS 0.21-0.54 deg against random motion's FE 0.31 (0.56)); with the upper arm still the axis
  # in sensor 1 and the heading offset trade off: refused
  - name: flexion_with_free_shoulder_hinge
    scenario: {motion: {kind: fe_shoulder, duration_s: 30}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.5, fe_rms_deg: 0.8, delta_rms_deg: 0.5}
    min: {identifiable: 1, hinge: 1, signs_ok: 1}
  - name: loose_mount_flagged
    scenario: {motion: {kind: random, duration_s: 30, rate_hz: 40}, mounting: {s1: {loose_deg: 20, loose_bandwidth_hz: 1}, s2: {loose_deg: 20, loose_bandwidth_hz: 1}}}
    seeds: [1, 2]
    max: {identifiable: 0}
  # a 10 deg loose forearm mount: the axes 20 to 60 deg off, refused (5 deg is answered with its
  # spread of 2 to 5 deg as the stated uncertainty: AxisSpreadTest.StatesTheUncertaintyOfALooseMount)
  - name: loose_mount_10deg_flagged
    scenario: {motion: {kind: random, duration_s: 30, rate_hz: 40}, mounting: {s2: {loose_deg: 10, loose_bandwidth_hz: 1}}}
    seeds: [3, 4, 5]
    max: {identifiable: 0}
  # 2 deg: answered, with errors the spread (1 to 2 deg) covers
  - name: loose_mount_2deg_answered
    scenario: {motion: {kind: random, duration_s: 30, rate_hz: 40}, mounting: {s2: {loose_deg: 2, loose_bandwidth_hz: 1}}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 6.25, axis2_err_deg: 3.85}
    min: {identifiable: 1}
  # raw signals through this project's fusion: the magnetic lab, 9D and 6D, and at 8x
  # its disturbance strength (where the seed's line gives delta 26 deg at worst: auto must hold)
  - name: magnetic_lab_fusion9d
    scenario: magnetic_lab.yaml
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.2, axis2_err_deg: 1.15, delta_rms_deg: 1.1, fe_rms_deg: 1.2, ps_rms_deg: 1.9}
    min: {identifiable: 1, converged: 1}
  - name: magnetic_lab_fusion6d
    scenario: magnetic_lab.yaml
    set: {sensors: {orientation: {source: fusion6d}}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.3, axis2_err_deg: 1.25, delta_rms_deg: 1.35, fe_rms_deg: 1.3, ps_rms_deg: 1.85}
    min: {identifiable: 1, converged: 1}
  - name: magnetic_lab_8x_fusion9d_auto
    scenario: magnetic_lab.yaml
    set: {motion: {duration_s: 30}, magnetic: {scale: 8}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 1.85, axis2_err_deg: 0.65, delta_rms_deg: 8.85, fe_rms_deg: 8.5, ps_rms_deg: 8.9}
    min: {identifiable: 1}
  # the magnetic lab as real recordings see it (stale magnetometer calibration, a motor): the
  # relative heading wanders by tens of degrees in the minute; the gyro heading takes it out
  - name: magnetic_lab_real_fusion9d
    scenario: magnetic_lab_real.yaml
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.55, axis2_err_deg: 0.45, delta_rms_deg: 0.7, fe_rms_deg: 1.95, ps_rms_deg: 2.4}
    min: {identifiable: 1, converged: 1}
  # optical reference with occluded markers (NaN), the first second among them: the zero point
  # and the signs from the samples that have reference angles (the old code: NaN angles)
  - name: occluded_reference
    scenario: {reference: {occlusions_per_s: 0.2, occlusion_s: 0.5, occluded_start_s: 1.0}}
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 0.6, axis2_err_deg: 0.5, fe_rms_deg: 0.95, ps_rms_deg: 1.15}
    min: {identifiable: 1, signs_ok: 1}
  # soft mounts (sweeps/soft_mount.yaml): the upper-arm sensor wobbling 3 deg RMS at up to 10 Hz.
  # The gyros as recorded give the degenerate answer (refused); the default low-passes them and
  # answers (measured seeds 2-4: FE / PS error std 1.9-2.2 / 2.2-3.2 deg, axes up to 5.8 deg off)
  - name: soft_mount_3deg_gyros_as_recorded_flagged
    scenario: {motion: {kind: random, duration_s: 60, rate_hz: 40}, mounting: {s1: {loose_deg: 3, loose_bandwidth_hz: 10}}, estimator: {gyro_lowpass: "off"}}
    seeds: [2, 3, 4]
    max: {identifiable: 0}
  - name: soft_mount_3deg_lowpassed
    scenario: {motion: {kind: random, duration_s: 60, rate_hz: 40}, mounting: {s1: {loose_deg: 3, loose_bandwidth_hz: 10}}}
    seeds: [2, 3, 4]
    max: {axis1_err_deg: 8.7, axis2_err_deg: 4.5, fe_std_deg: 3.4, ps_std_deg: 4.8}
    min: {identifiable: 1}
  # soft pads under both sensors (../soft_pad.yaml: the real chain's foam pads fitted, resonant at
  # 11 Hz). The gyros as recorded give the degenerate answer (refused, as the real foam pads are);
  # the default low-passes them and answers (measured seeds 1-3: axes 2.5-6.4 / 2.6-3.3 deg off,
  # FE / PS RMS 2.0-2.4 / 1.1-4.0 deg)
  - name: soft_pad_gyros_as_recorded_refused
    scenario: soft_pad.yaml
    set: {estimator: {gyro_lowpass: "off"}}
    seeds: [1, 2, 3]
    max: {identifiable: 0}
  - name: soft_pad_lowpassed
    scenario: soft_pad.yaml
    seeds: [1, 2, 3]
    max: {axis1_err_deg: 8.4, axis2_err_deg: 4.4, fe_rms_deg: 3.1, ps_rms_deg: 5.3}
    min: {identifiable: 1}
