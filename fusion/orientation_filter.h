// Orientation fusion for one IMU: gyroscope + accelerometer (6D) and magnetometer (9D).
//
// The structure follows the ideas of VQF (Laidig and Seel 2023, "VQF: Highly accurate IMU
// orientation estimation with bias estimation and magnetic disturbance rejection"); the code is
// this project's own. The orientation is kept as a product of three parts:
//
//   q_ES9 = Rz(delta_mag) * q_E6I * q_IS
//
//   q_IS       strapdown integration of the bias-corrected gyro, q_IS <- q_IS * Exp((w - b) dt),
//              into an almost inertial frame I that drifts only with the residual bias;
//   q_E6I      inclination correction: the accelerometer, rotated into I and low-passed there
//              (second-order Butterworth, time constant tau_acc_s), is turned onto earth z.
//              Low-passing in I, not in S, averages out the linear accelerations of motion while
//              the rotation is taken out exactly by q_IS;
//   delta_mag  heading correction about earth z, so that the horizontal magnetic field points to
//              x (first-order, time constant tau_mag_s), with disturbed samples rejected.
//
// q_E6S = q_E6I * q_IS is the 6D orientation: z up, heading arbitrary (the sensor's heading at
// the first sample) and drifting with the vertical component of the residual gyro bias. q_ES9
// has x towards magnetic north (the horizontal field), z up, y west.
//
// Gyro bias b [rad/s, sensor coordinates] is a Kalman filter state with covariance P:
//   rest (|w - w_lp| and |a - a_lp| below thresholds for rest_min_time_s):  z = w_lp, H = I;
//   motion: the inclination correction rate omega_c (earth x, y) is what the residual bias
//     r = b_true - b turns the vertical by, omega_c = -[R_E6S r]_xy, so H = -[R_E6S]_xy, which
//     observes a different combination of the sensor axes at each orientation;
//   process noise: P grows to bias_sigma_init^2 over bias_forgetting_time_s.
//
// Magnetic disturbance: a sample is disturbed when |m| differs from the reference norm by more
// than mag_norm_threshold (relative) or the dip angle from the reference dip by more than
// mag_dip_threshold_deg. Disturbed samples do not correct the heading. A steady new field seen for
// mag_new_time_s while the sensor turns becomes the new reference (the room changed); after
// mag_max_rejection_time_s of rejection the correction resumes mag_rejection_factor times faster.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <utility>
#include <vector>

namespace elbowcal::fusion {

// What the user tunes; the defaults suit a 50 to 400 Hz MEMS IMU on a human limb.
struct FilterParams {
  double tau_acc_s = 2.0;  // time constant of the accelerometer low-pass in I [s]
  double tau_mag_s = 9.0;  // time constant of the magnetometer heading correction [s]

  bool rest_bias_estimation = true;      // estimate the gyro bias at rest
  bool motion_bias_estimation = true;    // estimate it from the inclination correction in motion
  double bias_sigma_init_deg_s = 0.5;    // prior std of each bias component [deg/s]
  double bias_forgetting_time_s = 100;   // time for P to grow back to the prior [s]
  double bias_clip_deg_s = 2.0;          // largest bias estimate per component [deg/s]
  double bias_sigma_motion_deg_s = 1.0;  // std of one motion measurement per tau_acc_s [deg/s]
  double bias_sigma_rest_deg_s = 0.03;   // std of one rest measurement per rest_filter_tau_s

  double rest_min_time_s = 1.5;           // rest must last this long before it counts [s]
  double rest_filter_tau_s = 0.5;         // low-pass of gyro and acc for rest detection [s]
  double rest_gyr_threshold_deg_s = 2.0;  // largest |w - w_lp| at rest [deg/s]
  double rest_acc_threshold_m_s2 = 0.5;   // largest |a - a_lp| at rest [m/s^2]

  bool mag_disturbance_rejection = true;
  double mag_norm_threshold = 0.1;          // relative deviation of |m| that is a disturbance
  double mag_dip_threshold_deg = 10;        // deviation of the dip angle that is a disturbance
  double mag_ref_tau_s = 20;                // the reference follows undisturbed samples this slowly
  double mag_new_time_s = 20;               // a steady new field is accepted after this long [s]
  double mag_new_first_time_s = 5;          // the same, before any correction was made [s]
  double mag_new_min_gyr_deg_s = 20;        // time counts for a new field only while turning
  double mag_min_undisturbed_time_s = 0.5;  // undisturbed this long before correcting [s]
  double mag_max_rejection_time_s = 60;     // longest rejection before correcting anyway [s]
  double mag_rejection_factor = 2;          // correction speed-up after that

  // Throws std::invalid_argument naming the first field out of range.
  void Validate() const;
};

// Derived once from the params and the sample time.
struct FilterCoefficients {
  double dt_s = 0;
  std::array<double, 3> acc_b{};  // Butterworth numerator
  std::array<double, 2> acc_a{};  // Butterworth denominator (a1, a2; a0 = 1)
  double acc_init_samples = 1;    // samples of the running mean before the filter takes over
  double k_rest = 0;              // first-order low-pass gain of the rest filters
  double k_mag = 0;               // heading correction gain per sample
  double k_mag_ref = 0;           // reference norm/dip follow-up gain per sample
  double bias_p0 = 0;             // prior variance of a bias component [(rad/s)^2]
  double bias_q = 0;              // process noise per sample [(rad/s)^2]
  double bias_r_motion = 0;       // motion measurement variance per sample [(rad/s)^2]
  double bias_r_rest = 0;         // rest measurement variance per sample [(rad/s)^2]
  double bias_clip = 0;           // [rad/s]

  FilterCoefficients() = default;
  FilterCoefficients(const FilterParams& p, double dt_s);
};

// What changes from sample to sample; a fresh State is what Reset() restores.
struct FilterState {
  Eigen::Quaterniond q_IS = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond q_E6I = Eigen::Quaterniond::Identity();
  double delta_mag_rad = 0;

  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d bias_P =
      Eigen::Matrix3d::Zero();  // set from the coefficients on the first sample

  // accelerometer low-pass in I: running mean until tau_acc_s has passed, then the filter
  Eigen::Vector3d acc_lp_I = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 2> acc_filter{Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  double acc_samples = 0;  // samples so far (the running mean's count)
  bool acc_initialized = false;
  Eigen::Vector2d last_correction_rate_E = Eigen::Vector2d::Zero();  // omega_c [rad/s]

  // rest detection
  Eigen::Vector3d rest_gyr_lp = Eigen::Vector3d::Zero();
  Eigen::Vector3d rest_acc_lp = Eigen::Vector3d::Zero();
  double rest_time_s = 0;
  bool rest = false;

  // magnetometer
  bool mag_ref_valid = false;
  double mag_ref_norm = 0, mag_ref_dip_rad = 0;
  double mag_cand_norm = 0, mag_cand_dip_rad = 0, mag_cand_time_s = 0;
  double mag_undisturbed_time_s = 0, mag_rejection_time_s = 0;
  bool mag_disturbed = false;
  bool mag_corrected = false;  // a heading correction has been made
  double mag_corrections = 0;  // how many (the first ones average: gain max(k_mag, 1 / count))
};

class OrientationFilter {
 public:
  explicit OrientationFilter(double sample_time_s, const FilterParams& params = {});

  // One sample: gyro [rad/s], accelerometer (specific force) [m/s^2], magnetometer [any unit],
  // all in sensor coordinates. The 6D update ignores the magnetometer.
  void Update(const Eigen::Vector3d& gyr_rad_s, const Eigen::Vector3d& acc_m_s2);
  void Update(const Eigen::Vector3d& gyr_rad_s,
              const Eigen::Vector3d& acc_m_s2,
              const Eigen::Vector3d& mag);

  Eigen::Quaterniond quat6d() const;  // q_E6S
  Eigen::Quaterniond quat9d() const;  // q_E9S = Rz(delta_mag) q_E6S

  const FilterParams& params() const { return params_; }
  const FilterCoefficients& coefficients() const { return coeffs_; }
  const FilterState& state() const { return state_; }
  Eigen::Vector3d bias_rad_s() const { return state_.bias_rad_s; }
  // std of the bias estimate per sensor axis [rad/s]
  Eigen::Vector3d bias_sigma_rad_s() const;
  bool rest() const { return state_.rest; }
  bool mag_disturbed() const { return state_.mag_disturbed; }

  // Back to a fresh filter.
  void Reset() { state_ = FilterState{}; }

  // Takes over the state of a filter that ran the other way in time (negated gyro, samples in
  // reverse) up to this filter's first sample: orientation (its 9D one when the backward filter
  // corrected the heading), bias, rest and magnetometer state; the accelerometer low-pass starts
  // settled on the vertical. An offline warm start: the first samples are then fused as by a
  // filter that had been running before the recording began.
  void StartFrom(const OrientationFilter& backward);

 private:
  void UpdateGyr(const Eigen::Vector3d& gyr);
  void UpdateAcc(const Eigen::Vector3d& gyr, const Eigen::Vector3d& acc);
  void UpdateMag(const Eigen::Vector3d& gyr, const Eigen::Vector3d& mag);

  FilterParams params_;
  FilterCoefficients coeffs_;
  FilterState state_;
};

// A run of samples whose gyro axis is at its range: first and last sample (0-based, both in it)
// and the axis (0, 1, 2: x, y, z of the sensor).
struct ClippedRun {
  size_t first = 0, last = 0;
  int axis = 0;
};

// FuseOffline's warm start [s]
inline constexpr double kWarmStartS = 10.0;

// Offline fusion of one sensor: a backward pass over the first warm_start_s seconds, then the
// forward pass from its state (OrientationFilter::StartFrom). mag may be null (6D). Returns
// q_E6S (6D) or q_E9S (9D) per sample.
//
// clipped_runs (in any order): the rotation the gyro did not measure in a run is lost to the
// forward pass, which then carries that error out of the run and takes it back only with the
// accelerometer's time constant. Two steps take it back sooner:
//   a backward pass: a filter run backwards in time from the last sample (started from the
//     forward pass's state there) enters the time after a run from the other side, where it has
//     not passed the run yet. So after each run, up to the middle of the time to the next one (to
//     the end after the last run), the backward pass's orientations are taken, turned about earth
//     z onto the forward pass's heading at that middle; within the run the two are blended
//     (slerp, the backward one's weight growing linearly over the run);
//   the lost rate: the rotation about the clipped axis that, added to the run's rates (a half
//     sine over the run, beyond the range), turns the orientation before the run onto the
//     inclination after it; taken where it halves the inclination's mismatch (where the axis is
//     near the vertical the inclination cannot tell it, and none is added). The fusion is run
//     again on the rates so completed, twice (the second time from the first's orientations).
// The rotation lost about the vertical (the 6D heading) is recovered by neither: what is, is the
// inclination, and the angles with it. forward_only, where given, receives the first forward
// pass's orientations (on the rates as given, without either step).
std::vector<Eigen::Quaterniond> FuseOffline(
    const std::vector<Eigen::Vector3d>& gyr_rad_s,
    const std::vector<Eigen::Vector3d>& acc_m_s2,
    const std::vector<Eigen::Vector3d>* mag,
    double sample_time_s,
    const FilterParams& params = {},
    double warm_start_s = kWarmStartS,
    const std::vector<ClippedRun>& clipped_runs = {},
    std::vector<Eigen::Quaterniond>* forward_only = nullptr);

}  // namespace elbowcal::fusion
