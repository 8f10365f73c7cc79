// Online calibration (beyond the seed, which names it as future work): samples arrive one at a
// time; axes and the heading offset are re-estimated over a sliding window with warm starts.
//
// Push() stores the sample (already rotated into its earth frame: the per-sample part of
// ConstraintData) in a ring buffer of fixed capacity, so memory stays constant. Every update_s it
// refits the seed's model on the last window_s seconds: Gauss-Newton warm-started from the
// previous solution (its heading line moved to the new window centre), and the full start
// strategy when there is no usable previous solution or the warm fit got worse than a fresh one
// would (every restart_every updates, or when the warm fit's RMS residual jumps). Between updates
// the estimate is the last fit's: delta(t) extrapolated along its line, the angles from the
// current axes. The verdict is the offline one on the window, the axis spread included (a fit
// whose axes move by more than calibration.max_axis_spread_deg when a tenth of the window is left
// out is not ready), nor is one whose window has reference angles that show the sensors exchanged.
// Signs and zero point: when the window holds samples with reference angles, as offline
// (ResolveAxisSigns, eqs. (14), (15)) on those samples, zeroed at the window's first reference
// sample; otherwise the neutral-pose zero point of eqs. (11), (12), the axes' signs kept
// continuous from update to update, the relative one from anatomy (carrying angle positive) and
// the common one by the offline hanging-arm rule on every sample pushed so far (HangingArmVote),
// so that both axes flip, once, where the first windows decided otherwise than the whole stream.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "common/recording.h"
#include "common/stats.h"
#include "estimator/calibration.h"
#include "estimator/joint_angles.h"
#include "estimator/joint_constraint.h"
#include "estimator/pipeline.h"
#include "fusion/orientation_filter.h"
#include "fusion/recording_fusion.h"

namespace elbowcal {

struct OnlineParams {
  double window_s = 8.0;      // sliding window [s]
  double update_s = 0.5;      // refit interval [s]
  double max_rate_hz = 1000;  // sizes the ring buffer: window_s * max_rate_hz samples
  int warm_iterations = 10;   // Gauss-Newton iterations of a warm refit
  int restart_every = 10;     // a full start scan every this many updates as a check
  CalibrationParams calibration;
  // orientations: file (the samples' quaternions) or fused here from the samples' raw signals,
  // 6d or 9d, by a causal OrientationFilter per sensor (no warm start: samples arrive live)
  fusion::Source orientation_source = fusion::Source::kFile;
  fusion::FilterParams fusion;
  double sample_time_s = 0;  // the filters' sample time, needed when fusing [s]
  // the heading each sensor's orientations turn by without its gyro (a 9D filter's magnetometer
  // corrections; UnexplainedTurn, summed as the samples arrive) taken out of sensor 2's before
  // the window's line is fitted, as offline (PipelineParams::gyro_heading); the estimate's
  // delta_rad is then the line's plus that turn. A step longer than 1.5 times the previous one
  // (a gap) counts as no turn.
  bool gyro_heading = true;
  // soft mounts, as offline (PipelineParams::gyro_lowpass auto): where a window's answer is
  // refused for a reason a sensor moving on its segment causes (LowpassMayHelp: the axis spread
  // above its limit among them), or its axis spread is above lowpass_try_above_spread_deg, the
  // window's gyros are low-passed at each cut-off of lowpass_grid_hz below 0.45 times its rate
  // (zero phase over the window, which is past) and fitted afresh; the identifiable fit with the
  // smallest spread is kept (OnlineEstimate::lowpass_hz). false: the gyros as recorded. Unlike
  // offline (1 deg) only refused windows try it by default: a window of seconds has a larger
  // spread than a whole recording on any mount.
  bool gyro_lowpass = true;
  std::vector<double> lowpass_grid_hz = {8.0, 5.66, 4.0, 2.83, 2.0};              // [Hz]
  double lowpass_try_above_spread_deg = std::numeric_limits<double>::infinity();  // [deg]
  // a window's answer is refused where its angles' stated uncertainty (FE or PS,
  // OnlineEstimate::angle_uncertainty) is above this [deg], as offline
  // (PipelineParams::max_angle_uncertainty_deg)
  double max_angle_uncertainty_deg = 20.0;
  // the axes do not change from window to window (a rigid or soft mount that stays put): each
  // ready window's axes enter a running combination, the principal direction of sum w j j^T with
  // w = (the share of the window not in the previous combined one) / (its axis spread)^2, older
  // windows forgotten with this time constant; the window's heading line is then refitted with
  // the combined axes fixed (FitHeadingWindow, from the window's own line, heading_memory_s) and
  // the angles are those of the combined axes. A window whose residual with the combined axes is
  // more than memory_misfit_factor times its own fit's (the sensor has moved on its segment)
  // answers with its own axes and halves the earlier windows' weight, so that a lasting misfit
  // forgets them within a window's length. 0: each window's own axes [s]
  double axes_memory_s = 60.0;
  double memory_misfit_factor = 1.5;
  // a gyro axis at its measuring range (the third run and those after it of at least five
  // samples within 5 % of the largest |value| seen so far, flat inside and entered by a step more
  // than four times its mean inner step, or left by one, as the offline screening's
  // GyroSaturation; a larger value starts the count afresh): the rate beyond it is
  // lost, so the orientations and angles are off from the run until the filter recovers; the
  // estimates are not ready from the run's fifth sample (its end, where only the step out shows it)
  // until this long after its end (OnlineEstimate::gyro_clipped; three of the filter's 2 s
  // accelerometer time constants: on the real pendulum 2 s left 10 to 20 deg) [s]. 0: not
  // looked for
  double clipped_settle_s = 6.0;
  // the refitted line's prior: the earlier ready windows' lines as one, each window's data
  // counted by its new share and their information forgotten with this time constant (a
  // recursive least-squares estimate of the heading line across windows; over minutes the line
  // does not hold, so a memory of 100 s does worse than one of 10 to 30 on the real chain). 0:
  // each window's line from its data alone [s]
  double heading_memory_s = 30.0;
  // the joint model: kElbow (the seed's 2-DoF model) or kHinge (hinge.h: the window's line fit,
  // its mirror answer and verdict, FitHingeWindow); online there is no kAuto
  JointModel joint = JointModel::kElbow;
  HingeParams hinge;
  double strong_evidence_bic = PipelineParams{}.strong_evidence_bic;  // the hinge's mirror test

  void Validate() const;  // throws std::invalid_argument naming the field
};

// The offline options' online counterparts: the calibration's options and limits, the gyro
// heading (auto and on: on), the fusion filter's options, the angles' uncertainty limit, the
// gyro low-pass (off: off; auto: a refused window tries the grid; a cut-off: a refused window
// tries that one) and the joint model (hinge: the hinge; elbow and auto: the elbow). The
// orientation source and the filters' sample time are the recording's, left to the caller.
OnlineParams OnlineParamsFrom(const PipelineParams& offline);

struct OnlineSample {
  double t_s = 0;
  Eigen::Vector3d w_S1, w_S2;
  Eigen::Quaterniond q_E1S1, q_E2S2;  // not read when the calibrator fuses
  // raw signals, sensor coordinates: read when the calibrator fuses (mag for 9d only)
  Eigen::Vector3d acc_S1 = Eigen::Vector3d::Zero(), acc_S2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d mag_S1 = Eigen::Vector3d::Zero(), mag_S2 = Eigen::Vector3d::Zero();
  // optional reference angles (an optical system's), ISB z-x'-y'' [deg]
  bool has_reference = false;
  double ref_fe_deg = 0, ref_carrying_deg = 0, ref_ps_deg = 0;
};

struct OnlineEstimate {
  bool ready = false;         // a usable fit exists
  bool identifiable = false;  // of the last fit, with its axis spread within the limit
  // the window's reference angles agree with the two sensors exchanged (ExchangedSensorsRms):
  // not identifiable
  bool sensors_exchanged = false;
  // the window's reference angles name a mistake, the exchange or another (in radians, offset in
  // time, far from the angles: ReferenceMistakeVerdict): not identifiable; which it is, with
  // its numbers, is the calibrator's reference_verdict()
  bool reference_mistake = false;
  AxisSpread axis_spread;  // of the last fit on its window (AxisSpreadOf)
  // the angles' stated uncertainty on the last fit's window (AngleUncertaintyOf, as offline:
  // the angles' jackknife over the window's folds with the carrying angle's std there) [deg]
  AngleUncertainty angle_uncertainty;
  Eigen::Vector3d j1_S1 = Eigen::Vector3d::Zero(), j2_S2 = Eigen::Vector3d::Zero();
  double delta_rad = 0;         // of the orientations as given (the gyro heading included)
  double gyro_heading_rad = 0;  // eps1 - eps2 taken out (OnlineParams::gyro_heading)
  // the angles; a hinge's: fe_deg the hinge angle, carrying_deg and ps_deg NaN, j2_S2 the hinge
  // axis in S2 (and angle_uncertainty's ps parts 0)
  double fe_deg = 0, carrying_deg = 0, ps_deg = 0;
  JointModel joint_model = JointModel::kElbow;
  bool zeroed_from_reference = false;  // signs and zero point from reference angles
  bool updated = false;                // this Push refitted
  double lowpass_hz = 0;  // the last fit's gyros low-passed at this cut-off (0: as recorded)
  // the axes' combination (OnlineParams::axes_memory_s): the ready windows added to it so far and
  // its standard error, 1 / sqrt(sum w) [deg]; 0 windows: the last answer is its window's own axes
  int axes_windows = 0;
  double axes_se_deg = 0;
  // the last refit's window on its own: its refusal (kNone where it is answered by itself; the
  // hinge's: kAxisSpread, kAnglesUncertain where those are above their limits), and whether the
  // answer holds the combination's axes because that window alone cannot tell them (hinge:
  // HoldHingeAxes)
  Refusal window_refusal = Refusal::kNone;
  bool axes_held = false;
  // a gyro at its range in a run that ended less than clipped_settle_s ago, or still on: not
  // ready (the angles are off by the rotation the gyro did not measure)
  bool gyro_clipped = false;
};

class OnlineCalibrator {
 public:
  explicit OnlineCalibrator(const OnlineParams& params = {});
  // A sample the offline reader would refuse (not finite, out of range, a quaternion that is not
  // unit, time not after the last sample's) throws std::invalid_argument naming it, and the
  // calibrator is left as it was: a NaN never enters the window, so no angle becomes NaN.
  OnlineEstimate Push(const OnlineSample& s);
  // back to a fresh instance's state (same parameters)
  void Reset();
  size_t buffered() const { return state_.count; }
  int updates() const { return state_.updates; }
  // the last refit's verdict against the window's reference angles (kNone: none)
  const Verdict& reference_verdict() const { return state_.reference_verdict; }
  // the last refit's window on its own (OnlineEstimate::window_refusal, with its detail)
  const Verdict& window_verdict() const { return state_.window_verdict; }

 private:
  void Refit();
  // the hinge's refit on the window (OnlineParams::joint kHinge)
  void RefitHinge();
  // the hinge angle of a sample at delta [deg], continuing the previous one's
  double HingeAngleOf(const OnlineSample& s, double delta_rad);
  // the buffered samples as the window's ConstraintData
  void LoadWindow();
  LocalSolution Solve(const ConstraintData& data,
                      const LinearHeadingParams& start,
                      const CalibrationParams& options,
                      double abandon) const;
  // the best of best and the fits from GlobalStarts
  LocalSolution SolveFromGlobalStarts(const ConstraintData& data, LocalSolution best) const;
  CalibrationResult WindowVerdict(const ConstraintData& data,
                                  const LocalSolution& sol,
                                  AxisSpread* spread,
                                  AngleUncertainty* uncertainty) const;
  void FitLowPassed(LocalSolution* best, CalibrationResult* r);
  void ChooseSigns(const CalibrationResult& r, bool first);
  // the window's line with the axes fixed (fixed: their residual), from (a, b), its prior the
  // heading memory
  struct CombinedLine {
    double a_rad_s = 0, b_rad = 0;  // at the window's centre
    Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
    double rms_rad_s = 0;  // the data's RMS residual on it
  };
  CombinedLine FitCombinedLine(const FixedAxesResidual& fixed, double a_rad_s, double b_rad);
  // the window's own axes added to the combination (OnlineParams::axes_memory_s): the combined
  // axes and line, or none where the window keeps its own answer
  struct Combined {
    Eigen::Vector3d j1, j2;
    CombinedLine line;
    double window_spread_deg = 0;  // the window's own axis spread (its weight's)
  };
  template <typename Prepare>
  std::optional<Combined> Combine(const Eigen::Vector3d& own1,
                                  const Eigen::Vector3d& own2,
                                  double a_rad_s,
                                  double b_rad,
                                  const Prepare& prepare);
  // the elbow's window in the combination; r takes its answer and uncertainty
  void CombineAxes(CalibrationResult* r);
  // the hinge's: *h and *angle_se_deg take the combined answer; false where the window keeps its
  // own
  bool CombineHingeAxes(HingeResult* h, double* angle_se_deg);
  // a hinge window refused for too little information: *h and *angle_se_deg take the
  // combination's axes and the window's line on them; false where there is none to hold or it
  // does not fit the window
  bool HoldHingeAxes(HingeResult* h, double* angle_se_deg);
  void KeepLine(const CombinedLine& line);  // the heading memory becomes the line's
  // the carrying angle over the window with axes j1, j2 and the line
  Summary CarryingWith(const Eigen::Vector3d& j1,
                       const Eigen::Vector3d& j2,
                       const CombinedLine& line) const;
  // signs and zero point from the window's reference angles; false when it has none
  bool ZeroFromReference(const Eigen::Vector3d& j1, const Eigen::Vector3d& j2);
  OnlineParams params_;
  // ring buffer of the per-sample data
  std::vector<OnlineSample> samples_;
  std::vector<Eigen::Matrix3d> R1_, R2_;
  std::vector<Eigen::Vector3d> w1_, w2_;
  ConstraintData window_;           // reused between refits (no reallocation after the first)
  ConstraintData lowpassed_;        // the window low-passed, where the fit kept is on it
  std::vector<double> window_t_s_;  // the window's times [s]
  // one filter per sensor when fusing (their state is reset with the rest)
  std::optional<fusion::OrientationFilter> filter1_, filter2_;
  // what changes while running; Reset() restores a fresh one
  struct State {
    size_t head = 0, count = 0;
    double next_update_s = 0;
    int updates = 0;
    bool have_fit = false;
    double fit_rms = 0;
    LinearHeadingParams fit;      // the answer's (with the combined axes)
    LinearHeadingParams own_fit;  // the window's own, the next window's warm start
    double fit_t_ref_s = 0;
    // the axes' combination: sum w j j^T per axis, sum w, the last window's centre added
    Eigen::Matrix3d memory_j1 = Eigen::Matrix3d::Zero(), memory_j2 = Eigen::Matrix3d::Zero();
    double memory_weight = 0, memory_t_s = 0;
    // sum w rms^2 of the windows' residual on the axes they were answered with (the
    // combination's typical misfit: sqrt(memory_sq_sum / memory_weight)) [rad^2/s^2]
    double memory_sq_sum = 0;
    int memory_windows = 0;
    // the heading line's estimate across windows: [a, b] at the last ready window's centre, its
    // information, the windows it holds
    Eigen::Matrix2d heading_information = Eigen::Matrix2d::Zero();
    Eigen::Vector2d heading_x = Eigen::Vector2d::Zero();
    double heading_t_s = 0;
    int heading_windows = 0;
    double axes_se_deg = 0;
    // the last refit's window on its own (the hinge's axis spread and angle uncertainty above
    // their limits without detail: the estimate has their numbers)
    Verdict window_verdict;
    bool axes_held = false;  // HoldHingeAxes answered it
    // the clipped-run search per sensor and axis (OnlineParams::clipped_settle_s): the largest
    // |rate| so far, the run within 5 % of it (its length, entry step, sum of inner steps), the
    // previous rate; estimates not ready up to clipped_until_s
    struct ClipSearch {
      double range = 0, entry = 0, inner = 0, previous = 0;
      int length = 0;
      bool flagged = false;
      int runs = 0;  // at this range so far
    } clip[2][3];
    double clipped_until_s = -std::numeric_limits<double>::infinity();
    double lowpass_hz = 0;  // the fit's (warm starts only from a fit on the gyros as recorded)
    bool identifiable = false;
    AxisSpread axis_spread;
    AngleUncertainty angle_uncertainty;
    Eigen::Vector3d j1 = Eigen::Vector3d::Zero(), j2 = Eigen::Vector3d::Zero();
    // segment-to-sensor orientations of the angles (eqs. 11, 12, or 14, 15 with a reference)
    SegmentAlignment align;  // eqs. (11), (12), or zeroed from reference angles
    bool zeroed_from_reference = false;
    // the hanging-arm rule's evidence on the samples up to voted_until_s (without reference)
    HangingArmVote vote;
    double voted_until_s = -std::numeric_limits<double>::infinity();
    bool sensors_exchanged = false;
    Verdict reference_verdict;  // ExchangedSensorsVerdict, else ReferenceMistakeVerdict
    // the gyro heading: each sensor's turn so far, and the previous sample it continues from
    double eps1 = 0, eps2 = 0, last_dt_s = 0;
    bool have_previous = false;
    OnlineSample previous;  // its orientations as given
    size_t pushed = 0;      // samples accepted since the last reset
    double last_t_s = 0;    // the last accepted sample's time
    // the hinge angle's frame: a direction perpendicular to the axis in S2 (x2), where it points
    // at the zero point in S1 (x1, y1 = j1 x x1), the zero point's angle (offset) and the last
    // angle (the next continues it) [rad]
    Eigen::Vector3d hinge_x1 = Eigen::Vector3d::Zero(), hinge_y1 = Eigen::Vector3d::Zero();
    Eigen::Vector3d hinge_x2 = Eigen::Vector3d::Zero();
    double hinge_offset_deg = 0, hinge_last_rad = 0;
    bool have_hinge_frame = false;
  } state_;
  // the clipped-run search on a sample's rates (OnlineParams::clipped_settle_s)
  void SearchClippedRuns(const OnlineSample& s);
  // throws std::invalid_argument naming the sample and the field unless s is finite, within the
  // readers' ranges, its quaternions unit (where they are read) and its time after the last
  void CheckSample(const OnlineSample& s) const;
};

// A whole recording pushed through an OnlineCalibrator, measured against reference axes (the
// offline solution, say).
struct OnlineRun {
  std::vector<OnlineEstimate> estimates;  // per sample
  double convergence_s = NAN;  // first time after which the axes stay within tol of the reference
  double mean_push_us = 0;     // wall time per Push, mean and worst [us]
  double max_push_us = 0;
  int updates = 0;
  Verdict reference_verdict;  // the last refit's (OnlineCalibrator::reference_verdict)
  Verdict window_verdict;     // the last refit's window's own (OnlineCalibrator::window_verdict)
};
OnlineRun RunOnline(const Recording& rec,
                    const OnlineParams& params,
                    const Eigen::Vector3d& ref_j1,
                    const Eigen::Vector3d& ref_j2,
                    double tol_deg = 2.0);

}  // namespace elbowcal
