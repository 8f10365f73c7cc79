# LPMS export (a public arm-kinematics project's logger): IMU (1) on the upper arm, (0) on the forearm.
# Gyro in deg/s, accelerometer in g, magnetometer in uT, quaternions w, x, y, z earth to sensor.
# elbowcal calibrate FILE.csv --columns examples/column_maps/lpms_1_upper.yaml --out r.json
gyro_unit: deg/s
acc_unit: g
quat_kind: passive
t: IMU_TIMESTAMP(0)_0
gyr1_x: IMU_GYROSCOPE(1)_0
gyr1_y: IMU_GYROSCOPE(1)_1
gyr1_z: IMU_GYROSCOPE(1)_2
acc1_x: IMU_ACCELEROMETER(1)_0
acc1_y: IMU_ACCELEROMETER(1)_1
acc1_z: IMU_ACCELEROMETER(1)_2
mag1_x: IMU_MAGNETOMETER(1)_0
mag1_y: IMU_MAGNETOMETER(1)_1
mag1_z: IMU_MAGNETOMETER(1)_2
quat1_w: IMU_QUATERNION(1)_0
quat1_x: IMU_QUATERNION(1)_1
quat1_y: IMU_QUATERNION(1)_2
quat1_z: IMU_QUATERNION(1)_3
gyr2_x: IMU_GYROSCOPE(0)_0
gyr2_y: IMU_GYROSCOPE(0)_1
gyr2_z: IMU_GYROSCOPE(0)_2
acc2_x: IMU_ACCELEROMETER(0)_0
acc2_y: IMU_ACCELEROMETER(0)_1
acc2_z: IMU_ACCELEROMETER(0)_2
mag2_x: IMU_MAGNETOMETER(0)_0
mag2_y: IMU_MAGNETOMETER(0)_1
mag2_z: IMU_MAGNETOMETER(0)_2
quat2_w: IMU_QUATERNION(0)_0
quat2_x: IMU_QUATERNION(0)_1
quat2_y: IMU_QUATERNION(0)_2
quat2_z: IMU_QUATERNION(0)_3
