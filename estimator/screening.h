// Checks of a recording before it is calibrated: what the data themselves say about their own
// quality and conventions, so that a convention mistake or a glitch does not become a confident
// wrong answer.
//
// Gyro spikes: a Hampel filter on every gyro axis. A sample whose rate is further than
// spike_mads scaled median absolute deviations of its +-2 window (and spike_min_rad_s) from the
// window's median is replaced, on that sensor's three axes, by the window's medians. On clean
// data nothing is replaced (the threshold sits far above what smooth motion gives); each
// replacement is reported with its sample.
//
// Held samples (a dropout: a wireless sensor that repeats its last packet): runs of at least
// min_held samples whose gyro and quaternion (and accelerometer, magnetometer where present)
// repeat the previous sample exactly. No sensor in motion repeats seven floating-point values;
// the constraint would read the hold as the sensor stopping while the other moves, and the heading
// model as a heading excursion. They are bridged: gyro, accelerometer and magnetometer linearly,
// the orientation by slerp between the samples on either side (a hold at the end stays). At rest
// the bridge equals the hold.
//
// Gyro and orientation agree: over intervals of about interval_s (and, where they disagree there,
// 3 and 10 times it: white orientation noise matters less over longer intervals, a convention
// mistake does not), the rotation the orientations imply, r_q = 2 log(q_ES(k)^-1 q_ES(k+m))
// (S coordinates at k), is compared with the gyro's
// integrated rotation r_g over the same interval, as the median of |r_q - r_g| over the median
// |r_g| of the moving intervals, both without their components about the vertical (a heading
// offset that changes turns the orientation about the vertical without the gyro). Intervals,
// not consecutive samples: differencing divides the orientations' jitter by dt. When it
// is large the recording breaks the conventions (README) or the two were not recorded together; the
// check then tries the usual mistakes (quaternions stored x, y, z, w; the conjugate, i.e.
// earth-to-sensor; gyro in deg/s) and names the one that fits.
//
// Quaternions behind (or ahead of) their own gyro: an on-sensor filter's output delayed by its
// latency, or a logger that stamps the two streams apart. The same mismatch with the gyro shifted
// by up to max_quat_lag_s, in whole samples of a uniform time column: where one shift lowers it
// to two thirds or less (and below a quarter), each quaternion is taken from the row that lag
// away, the rows beyond the end continued with the gyro's rotation, and the lag is reported.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "common/recording.h"
#include "estimator/refusal.h"

namespace elbowcal {

struct ScreeningParams {
  bool bridge_holds = true;
  size_t min_held = 2;  // repeated samples in a row that are a hold
  bool despike = true;
  double spike_mads = 8.0;       // Hampel threshold in scaled MADs of the +-2 window
  double spike_min_rad_s = 0.5;  // and at least this far from the window's median [rad/s]
  bool check_conventions = true;
  double max_rate_mismatch = 0.5;  // gyro vs orientation mismatch above this is refused
  double interval_s = 0.1;         // the comparison's interval (at least one sample) [s]
  double moving_rate_rad_s = 0.2;  // intervals turning faster than this on average are compared
  size_t min_moving_samples = 20;  // fewer moving intervals: the check is skipped
  bool align_quaternions = true;   // quaternions behind their gyro are aligned with it
  double max_quat_lag_s = 0.1;     // the largest lag looked for [s]

  void Validate() const;  // throws std::invalid_argument naming the field
};

// A gyro axis that hit its measuring range: the rate there is not known (it was higher), so the
// orientations fused from it, and angles from them, are off after it until the fusion recovers
// (seconds). A natural peak of the rate curves, its steps growing smoothly away from it; a clipped
// one is flat at the range, entered and left in a step. Found as at least three runs of five or
// more samples within 5 % of the axis's largest |value|, each entered or left by a step more than
// four times its mean step inside. (The real pendulum's lowest segment: 10 runs at 10.5 rad/s.)
// What makes a run the range's (FindGyroSaturation, and the online calibrator's causal search):
// within kSaturationBand of the largest |value|, at least kSaturationMinLength samples, entered
// or left by a step more than kSaturationFlat times its mean inner step, kSaturationMinRuns runs.
inline constexpr double kSaturationBand = 0.95;
inline constexpr double kSaturationFlat = 4.0;
inline constexpr int kSaturationMinLength = 5;
inline constexpr int kSaturationMinRuns = 3;
struct GyroSaturation {
  int sensor = 0;          // 1 or 2
  int axis = 0;            // 0, 1, 2: x, y, z of the sensor
  double range_rad_s = 0;  // the axis's largest |value|: its range, as the data show it
  // the steep runs: first and last sample of each (0-based)
  std::vector<std::pair<size_t, size_t>> runs;
  size_t samples() const;  // in the runs
};
std::vector<GyroSaturation> FindGyroSaturation(const std::vector<Eigen::Vector3d>& w_S, int sensor);

// The error the clipped runs leave in the orientations, as an RMS over the recording [rad]. After
// a run a sensor's orientation is off by the rotation its gyro did not measure, and its filter
// turns it back towards the accelerometer's (and the magnetometer's) inclination over the next
// seconds, by more than the gyro says: that difference, the rotation of q_k^-1 q_k+1 minus the
// gyro's over the step (in sensor coordinates, summed from the run's end), is the correction made
// so far, and what remains of its sum over settle_s (or up to the sensor's next run) is the error
// still there. The orientations' own correction, so it holds for fused orientations and a
// file's alike; the part about the vertical a 6D filter does not correct, and the rotation lost
// within the run, are not in it. 0 without saturation.
double SaturationErrorRms(const std::vector<GyroSaturation>& saturation,
                          const Recording& rec,
                          double settle_s);

struct ScreeningResult {
  Recording recording;                     // the recording with gyro spikes replaced
  std::vector<size_t> spike_samples;       // sample indices (0-based) replaced, either sensor
  std::vector<size_t> held_samples;        // held samples bridged (0-based), either sensor
  std::vector<TimeGap> gaps;               // samples missing in the time column (reported only)
  std::vector<GyroSaturation> saturation;  // gyro axes at their range (reported only)
  // median relative gyro vs orientation mismatch of each sensor, as given (-1: not judged)
  double rate_mismatch[2] = {-1, -1};
  // each sensor's quaternions behind their gyro by this many samples (negative: ahead), as given;
  // nonzero: aligned in recording
  int quat_lag_samples[2] = {0, 0};
  double quat_lag_mismatch[2][2] = {{-1, -1}, {-1, -1}};  // the mismatch at lag 0 and at it
  bool conventions_ok = true;
  // when !conventions_ok: the larger mismatch against its limit, each sensor's, and the
  // convention mistake that explains them (Finding::kQuaternionsXyzw, ...), if one does
  RefusalDetail convention;
};

ScreeningResult ScreenRecording(const Recording& rec, const ScreeningParams& params = {});

// The median relative mismatch described above for one sensor; -1 when too few moving intervals.
double RateMismatch(const std::vector<double>& t_s,
                    const std::vector<Eigen::Vector3d>& w_S,
                    const std::vector<Eigen::Quaterniond>& q_ES,
                    const ScreeningParams& params);

// The heading an orientation stream turns by that its own gyro does not turn: per sample k, the
// sum over j < k of the twist about earth z (HeadingOf) of q(j+1) (q(j) exp(w dt))^-1, the gyro's
// rotation from j to j + 1 with the rate linear between the samples (to second order). A 9D filter
// whose magnetometer sees a disturbed field turns its heading without the sensor turning: this is
// that turn, eps(t) - eps(0) of q_meas = Rz(eps(t)) q_true, to within the gyro's bias integrated
// about the vertical (a slow drift) and its noise. White orientation noise does not accumulate
// (each sample's enters two steps with opposite signs). Over a time gap (a step longer than gap_s)
// the step is taken as no turn: the gyro's rate there is not known. 0 at the first sample; empty
// for fewer than 2.
std::vector<double> UnexplainedHeading(const std::vector<double>& t_s,
                                       const std::vector<Eigen::Vector3d>& w_S,
                                       const std::vector<Eigen::Quaterniond>& q_ES,
                                       double gap_s);

// One step of it: the twist about earth z of q1 (q0 exp(w dt))^-1, the gyro's rotation from
// rates w0 at q0 to w1 at q1 over dt (what the online calibrator sums, sample by sample).
double UnexplainedTurn(double dt_s,
                       const Eigen::Vector3d& w0_S,
                       const Eigen::Vector3d& w1_S,
                       const Eigen::Quaterniond& q0_ES,
                       const Eigen::Quaterniond& q1_ES);

}  // namespace elbowcal
