# Both sensors on soft pads as the shared real chain's foam pads (mounting.sN.pad): a rotation of
# the sensor on its segment, resonant at 11 Hz with a damping ratio of 0.1, driven by the
# segment's angular acceleration (the sensor lags it: 2, 0.3, 0.2 of it about x, y, z), by the
# site's acceleration tipping it about x and y (34 and 6 rad/s^2 per m/s^2: its centre of mass
# above the pad) and by a white drive (4 rad/s^2/sqrt(Hz)) for the content near the resonance
# that the simulator's smooth motions lack. These are the fits of the real foam IMUs' rates to
# their rigid twins' on the same segments (tools/soft_pad.py); 60 s of random motion at 40 Hz, as
# the chain's recordings. The wobble's rate: 28 to 46 % of the segment's, 83 to 93 % of its power
# above 8 Hz, peaking at 10.6 to 11.4 Hz (the real pads: 32 to 56 %, 77 to 88 %, 10.6 to 11.7 Hz);
# with the gyros as recorded the answer is the degenerate one (carrying angle 59 to 70 deg; the
# real pads: 64 deg, or an axis spread above the limit), refused; the default low-passes the
# constraint's gyros and answers (docs/scenarios.md has both side by side).
name: soft_pad
motion: {kind: random, duration_s: 60, rate_hz: 40}
heading: {preset: ""}
mounting:
  s1:
    pad: {natural_hz: 11, damping_ratio: 0.1, inertial: [2, 0.3, 0.2], tilt_per_m_s2: [-34, -6, 0],
          drive_rad_s2_sqrthz: 4}
  s2:
    pad: {natural_hz: 11, damping_ratio: 0.1, inertial: [2, 0.3, 0.2], tilt_per_m_s2: [-34, -6, 0],
          drive_rad_s2_sqrthz: 4}
