// The pipeline's steps shared by its files (estimator/pipeline.h): the elbow's heading model
// choice (heading_choice.cc), the screening and the checks after the angles (pipeline.cc), the
// hinge model's run (pipeline_hinge.cc). Not installed.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "estimator/hinge.h"
#include "estimator/joint_constraint.h"
#include "estimator/pipeline.h"
#include "estimator/screening.h"

namespace elbowcal::internal {

inline double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// a, b, t_ref of a result whose delta(t) is not a line: the least-squares line through it, so
// that the result's fields describe the model that was used, not the seed's line before it
// the least-squares line y = a (t - t0) + b through samples [begin, end) (a = 0 where the
// times do not differ)
struct Line {
  double a = 0, b = 0;
};
Line FitLine(const std::vector<double>& t,
             const std::vector<double>& y,
             size_t begin,
             size_t end,
             double t0);

void SetSummaryLine(const ConstraintData& d,
                    const std::vector<double>& delta,
                    CalibrationResult* c);

// the seed's line, its section 2.4 tracker and the flexible pwl / spline models, chosen by BIC
void ChooseAmongLines(const Recording& rec,
                      const ConstraintData& d,
                      const PipelineParams& params,
                      PipelineResult* result);

// the heading smoother and its refinements, against the seed's line (heading models smoother, auto)
void ChooseSmoother(const Recording& rec,
                    const ConstraintData& d,
                    const PipelineParams& params,
                    PipelineResult* result);

// Where the gyro heading was left in: how far the heading model's delta(t) is from what the
// orientations' own turns say it is. Their heading errors are the turns their gyros do not make
// (a 9D filter's magnetometer corrections, eps1 - eps2) plus the gyros' bias integrated, which
// over a window of kHeadingMissedWindowS is a line to within their noise; so delta(t) - (eps1 -
// eps2) is a line on each window for any heading model that follows the heading. The RMS about
// the windows' least-squares lines [rad] (each stretch between long time gaps on its own: a
// filter restarts there): tenths of a degree where the model follows, large where the constraint
// hardly sees the heading and the model missed the turns.
constexpr double kHeadingMissedWindowS = 20.0;
double HeadingMissedRad(const ConstraintData& d,
                        const std::vector<double>& delta_rad,
                        const std::vector<double>& eps_rad);

// t_r of eqs. (14), (15): params.zero_index, or the sample nearest params.zero_at_s
size_t ZeroIndexOf(const Recording& rec, const PipelineParams& params);

// the sample nearest k in time that has reference angles (k itself when it has them, or when the
// recording has none)
size_t NearestWithReference(const Recording& rec, size_t k);

// A check after the angles refuses the answer: not identifiable, the refusal given, no delta(t)
// and no angles
void RefuseAngles(Refusal refusal, const RefusalDetail& detail, PipelineResult* result);

// kAxisSpread's detail: the largest spread against the limit, with each clustering's
// ("time_deg", "fe_deg", "ps_deg")
RefusalDetail AxisSpreadDetail(const AxisSpread& spread, double limit_deg);

// What the low-pass's cut-off does not change, computed once: the screened recording (fused
// where asked) and the heading its orientations turn by without their gyros.
struct Screened {
  fusion::Source orientation_source = fusion::Source::kFile;
  ScreeningResult screening;
  // RelativeGyroHeading of the screened recording; empty where the conventions check failed or
  // the rates come from the orientations (they turn with them: nothing to take out or compare)
  std::vector<double> gyro_heading_rad;
  // fused here with a gyro at its range: the forward pass alone, without the backward pass after
  // the clipped runs (fusion::FuseOffline), whose corrections after each run show the rotation
  // the gyro lost there (SaturationDeg)
  std::optional<Recording> forward_fused;
};

// The orientations' error the gyros' clipped runs leave (SaturationErrorRms on the screened
// recording, or on the forward pass alone where this project fused it, over three of the
// fusion's accelerometer time constants; a file's orientations are taken to settle as this
// project's filter does) [deg]. 0 without saturation. With the backward pass after each run the
// fused orientations' error is less than that (the rotation lost within the run remains): an
// upper bound there.
double SaturationDeg(const Screened& screened, const PipelineParams& params);

// The hinge's verdict on its diagnostics (hinge.h), most specific first; kNone where it passes.
Verdict HingeVerdict(const HingeResult& h,
                     const ConstraintData& d,
                     const CalibrationParams& calibration,
                     const HingeParams& hinge);

// The hinge's axis spread (HingeAxisSpread) and its angle's: the standard error with each fold's
// axes (signed as h's; their angles zeroed at zero_index plus offset_deg, as `angle` is) and the
// stated uncertainty sqrt(se^2 + misfit^2 / 2 + saturation^2), offline and online alike.
struct HingeSpread {
  AxisSpread axes;
  double angle_se_deg = 0, uncertainty_deg = 0;
};
HingeSpread HingeSpreadOf(const ConstraintData& d,
                          const std::vector<double>& delta_rad,
                          const std::vector<double>& angle_deg,
                          const HingeResult& h,
                          size_t zero_index,
                          double offset_deg,
                          double saturation_deg);

// The hinge angle's stated uncertainty from its axes' part, the misfit of the axis seen from the
// two sensors (half of its square: the part of it about the hinge's perpendiculars that reaches the
// angle) and a clipped gyro's part [deg].
double HingeAngleUncertainty(double angle_se_deg, double rms_misfit_deg, double saturation_deg);

// Whether the hinge angle runs against the reference angle (NaN where there is none): their
// covariance over the samples with a reference is negative. The reference's sign for the axis.
bool AgainstReference(const std::vector<double>& angle_deg,
                      const std::vector<double>& reference_deg);

// The mirror answer of a hinge answer on delta: the axis in sensor 2 reversed, delta and the
// line turned by 180 deg (hinge.h), not yet diagnosed (DiagnoseHinge).
struct HingeMirror {
  HingeResult hinge;
  std::vector<double> delta_rad;
};
HingeMirror MirrorOf(const HingeResult& h, const std::vector<double>& delta_rad);

// The hinge's line on a window of data (the online calibrator's): the line's fit, its mirror
// answer taken where it fits better, and the verdict (the heading unobservable where the mirror
// fits as well). Offline, RunHinge adds the gyro heading's choice and the smoother.
struct HingeWindowFit {
  HingeResult hinge;
  std::vector<double> delta_rad;  // the line's, per sample
  Verdict verdict;
  bool mirror_ambiguous = false;  // the mirror answer fits as well (TakeBetterMirror)
};
HingeWindowFit FitHingeWindow(const ConstraintData& d,
                              const CalibrationParams& calibration,
                              const HingeParams& hinge,
                              double strong_evidence_bic);

// The hinge model on the screened recording (hinge.h): the line, the gyro heading taken out as
// for the elbow (auto: unless the orientations as given fit the line better on strong evidence),
// the smoother's delta(t) under heading models smoother and auto (alternating with the axes'
// closed form), the verdict, the hinge angle and the axes' jackknife spread.
// line: the line's fit on the screened recording where the caller has it already, else null
PipelineResult RunHinge(const Screened& screened,
                        const PipelineParams& params,
                        const HingeResult* line = nullptr);

}  // namespace elbowcal::internal
