# Soft pads under both sensors (../soft_pad.yaml, the real chain's foam pads fitted): the upper-arm
# pad's white drive near its resonance from none (the segment's smooth motion alone) to twice the
# fitted one (the forearm pad's as fitted), the constraint's gyros as recorded (gyro_lowpass off)
# against the default.
name: soft_pad
base: ../soft_pad.yaml
vary:
  mounting.s1.pad.drive_rad_s2_sqrthz: [0, 4, 8]
  estimator.gyro_lowpass: ["off", auto]
seeds: 6
