#include "frontend/refusal_messages.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace elbowcal {
namespace {

// The convention mistake a kConvention refusal names, in words.
const char* ConventionMistakeText(Finding finding) {
  switch (finding) {
    case Finding::kQuaternionsXyzw:
      return "the quaternions look stored as x, y, z, w (elbowcal reads w, x, y, z)";
    case Finding::kQuaternionsConjugated:
      return "the quaternions look conjugated (earth-to-sensor; elbowcal needs sensor-to-earth, "
             "v_E = q v_S q^-1)";
    case Finding::kGyroInDegS:
      return "the gyro looks recorded in deg/s (elbowcal needs rad/s)";
    case Finding::kGyroInEarthFrame:
      return "the gyro looks given in earth coordinates (elbowcal needs the sensor's own)";
    case Finding::kTimeInMilliseconds:
      return "the time column looks like milliseconds (elbowcal needs seconds; {--format generic "
             "--time-scale 0.001} converts)";
    case Finding::kTimeInMicroseconds:
      return "the time column looks like microseconds (elbowcal needs seconds; {--format generic "
             "--time-scale 1e-6} converts)";
    default:
      return "the orientations do not integrate the gyro (not recorded together, or another "
             "convention than the README's)";
  }
}

std::string ReferenceMistakeMessage(const RefusalDetail& d) {
  switch (d.finding) {
    case Finding::kReferenceInRadians:
      return fmt::format(
          "the reference angles look like radians: the angles move {:.0f} times as much as them "
          "(FE and PS spread {:.1f} deg against {:.2f}), and the zero point came from them; "
          "elbowcal reads reference angles in degrees (fe_deg, carrying_deg, ps_deg): convert "
          "them, or leave them out ({{--no-reference}})",
          d.value,
          d.Number("angles_std_deg"),
          d.Number("reference_std_deg"));
    case Finding::kReferenceOffsetInTime: {
      const double lag = d.Number("reference_lag_s");
      return fmt::format(
          "the angles disagree with the reference angles by {:.0f} deg RMS (FE {:.1f}, PS "
          "{:.1f}), and the reference angles seem offset in time: against the reference {:.2f} s "
          "{} the disagreement's spread falls from {:.1f} to {:.1f} deg (the optical system's "
          "clock not the IMUs'?); the zero point came from the reference: align its time column "
          "with the IMUs', or leave it out ({{--no-reference}})",
          d.value,
          d.Number("fe_rms_deg"),
          d.Number("ps_rms_deg"),
          std::abs(lag),
          lag > 0 ? "later" : "earlier",
          d.Number("spread_at_zero_deg"),
          d.Number("spread_at_lag_deg"));
    }
    default:
      return fmt::format(
          "the angles disagree with the reference angles by {:.0f} deg RMS (FE {:.1f}, PS {:.1f}) "
          "although the constraint fits: the reference follows another convention than "
          "elbowcal's (ISB z-x'-y'' angles in degrees, q_B1B2 = Rz(FE) Rx(carrying) Ry(PS); "
          "columns fe_deg, carrying_deg, ps_deg), or the answer is wrong (a heading offset the "
          "model does not follow, a sensor that moves on its segment); the zero point came from "
          "the reference: check it, or leave it out ({{--no-reference}})",
          d.value,
          d.Number("fe_rms_deg"),
          d.Number("ps_rms_deg"));
  }
}

std::string AxisSpreadMessage(const RefusalDetail& d, bool hinge) {
  if (hinge)
    return fmt::format(
        "the hinge axis depends on which part of the recording it comes from: leaving out a "
        "tenth of it moves it by {:.1f} deg (jackknife standard error; limit {:.1f} deg, option "
        "{{--max-axis-spread}}): a sensor that moves on its segment, or a joint that is not a "
        "hinge",
        d.value,
        d.limit);
  const std::pair<const char*, double> parts[] = {{"time", d.Number("time_deg")},
                                                  {"FE angle", d.Number("fe_deg")},
                                                  {"PS angle", d.Number("ps_deg")}};
  const auto worst = *std::max_element(
      std::begin(parts), std::end(parts), [](auto a, auto b) { return a.second < b.second; });
  return fmt::format(
      "the axes depend on which part of the recording they come from: leaving out a tenth of it "
      "(by {}) moves them by {:.1f} deg (jackknife standard error; limit {:.1f} deg, option "
      "{{--max-axis-spread}}): a sensor that moves on its segment (a loose mount), a heading "
      "offset the model does not follow, or large orientation errors",
      worst.first,
      d.value,
      d.limit);
}

std::string IllConditionedMessage(const RefusalDetail& d, bool hinge) {
  if (hinge)
    return fmt::format(
        "the hinge axis in sensor 1 and the heading offset trade off (relative singular value "
        "{:.3f}, at least {:.3f}): sensor 1's segment hardly tilts (still, or turning about the "
        "vertical only), so neither is identifiable; move it too",
        d.value,
        d.limit);
  return fmt::format(
      "ill-conditioned: sigma_min/sigma_max of the Jacobian is {:.2e} (need {:.1e}), the weakest "
      "direction is mostly {}; typical of motion that does not excite both hinges "
      "(flexion/extension only, pronation/supination only, shoulder only)",
      d.value,
      d.limit,
      d.finding == Finding::kWeakestJ1   ? "j1 (flexion/extension axis)"
      : d.finding == Finding::kWeakestJ2 ? "j2 (pronation/supination axis)"
                                         : "the heading offset");
}

std::string ImplausibleCarryingMessage(const RefusalDetail& d) {
  const double abs_beta = std::abs(d.value);
  return fmt::format(
      "implausible carrying angle: {:.1f} deg (the axes are {:.1f} deg from perpendicular; "
      "accepted |carrying angle| {:.1f} to {:.1f} deg, option {{--carrying-range}}); {}",
      d.value,
      abs_beta,
      d.limit,
      d.limit_high,
      abs_beta > 60 ? "j1 and j2 nearly parallel is the degenerate solution of motion that does "
                      "not excite both hinges (flexion only, say), or of a sensor that moves on "
                      "its segment"
                    : "a loose sensor, or a joint that is not of the seed's form");
}

std::string HeadingUnobservableMessage(const RefusalDetail& d) {
  if (d.finding == Finding::kHingeMirrorFitsAsWell)
    return fmt::format(
        "the hinge axis stays horizontal ({:.1f} deg from the vertical, RMS): its mirror answer, "
        "the axis in sensor 2 reversed and the heading offset turned by 180 deg, fits about as "
        "well ({:.2f} vs {:.2f} deg RMS), and the two give different hinge angles; reference "
        "angles tell them apart, and so do orientations with a common heading (fused with the "
        "magnetometer, {{--fusion 9d}}, in a field disturbed by less than 60 deg)",
        d.Number("hinge_axis_tilt_deg"),
        d.value,
        d.limit);
  return fmt::format(
      "the hinge axis stays within {:.1f} deg of the vertical (RMS; at least {:.1f}): the heading "
      "offset between the sensors is not observable there, and the hinge angle would take up its "
      "error",
      d.value,
      d.limit);
}

// The message with its option tokens still in braces.
std::string MessageWithTokens(Refusal refusal, const RefusalDetail& d, bool hinge) {
  switch (refusal) {
    case Refusal::kNone:
      return {};
    case Refusal::kTooShort:
      return fmt::format("too short: {:.2f} s, {:.0f} samples (need {:.1f} s and {:.0f} samples)",
                         d.value,
                         d.Number("samples"),
                         d.limit,
                         d.Number("min_samples"));
    case Refusal::kNotMoving:
      if (hinge)
        return fmt::format(
            "the hinge does not move: RMS rate about its axis {:.1f} deg/s (at least {:.1f})",
            d.value,
            d.limit);
      return fmt::format(
          "the elbow does not move (RMS FE rate {:.2f} deg/s, PS rate {:.2f} deg/s, need {:.1f})",
          d.Number("rms_fe_rate_deg_s"),
          d.Number("rms_ps_rate_deg_s"),
          d.limit);
    case Refusal::kImplausibleCarrying:
      return ImplausibleCarryingMessage(d);
    case Refusal::kConstraintDoesNotFit: {
      const double rms = d.Number("rms_residual_rad_s"), floor = d.Number("noise_floor_rad_s");
      return fmt::format(
          "the joint constraint does not fit: RMS residual {:.3g} rad/s is {:.0f}% of the "
          "relative angular rate (need below {:.0f}%) and {:.0f}x the gyro noise floor {:.2g} "
          "rad/s; a convention mistake (quaternion order or direction, gyro units), "
          "unsynchronized sensors, or sensors moving on their segments",
          rms,
          100 * d.value,
          100 * d.limit,
          floor > 0 ? rms / floor : 0.0,
          floor);
    }
    case Refusal::kFlexionOnly:
      return fmt::format(
          "flexion/extension only: pronation/supination is not excited (RMS rate {:.2f} deg/s, "
          "need {:.1f}), so j2 is not identifiable",
          d.value,
          d.limit);
    case Refusal::kPronationOnly:
      return fmt::format(
          "pronation/supination only: flexion/extension is not excited (RMS rate {:.2f} deg/s, "
          "need {:.1f}), so j1 is not identifiable",
          d.value,
          d.limit);
    case Refusal::kIllConditioned:
      return IllConditionedMessage(d, hinge);
    case Refusal::kNotConverged:
      if (hinge)
        return fmt::format("the hinge fit did not converge ({:.0f} iterations)",
                           d.Number("iterations"));
      return "the solver did not converge";
    case Refusal::kConvention:
      return fmt::format(
          "gyro and orientations disagree (median mismatch {:.2f} for sensor 1, {:.2f} for sensor "
          "2, need below {:.2f}): {}",
          d.Number("rate_mismatch_sensor1"),
          d.Number("rate_mismatch_sensor2"),
          d.limit,
          ConventionMistakeText(d.finding));
    case Refusal::kSensorsOffsetInTime:
      return fmt::format(
          "the two sensors' samples seem offset in time: pairing each sample of sensor 1 with "
          "sensor 2's {:.0f} ms {} lowers the constraint's RMS residual from {:.3g} to {:.3g} "
          "rad/s (clocks not synchronized?); align the time columns, or give {{--sensor2-lag "
          "{:.3f}}}",
          1e3 * std::abs(d.value),
          d.value > 0 ? "later" : "earlier",
          d.Number("rms_residual_at_zero_rad_s"),
          d.Number("rms_residual_at_lag_rad_s"),
          d.value);
    case Refusal::kExchangedSensors:
      return fmt::format(
          "the angles disagree with the reference angles (RMS {:.1f} deg) but agree with the two "
          "sensors exchanged (RMS {:.1f} deg): sensor 1's columns (gyr1, quat1) seem to hold the "
          "forearm and sensor 2's the upper arm; exchange them (sensor 1 is on the upper arm), "
          "unless it is the reference's fe_deg and ps_deg that are exchanged (the chain reversed "
          "looks the same)",
          d.Number("reference_rms_deg"),
          d.value);
    case Refusal::kReferenceMistake:
      return ReferenceMistakeMessage(d);
    case Refusal::kAxisSpread:
      return AxisSpreadMessage(d, hinge);
    case Refusal::kHeadingNotFollowed:
      return fmt::format(
          "the heading model does not follow the heading the orientations turn by without their "
          "gyros (a 9D filter's magnetometer): {:.1f} deg RMS apart beyond a line (limit {:.1f} "
          "deg), where the constraint hardly sees the heading; the {} would be off by as much "
          "(take it out: {{--gyro-heading on}})",
          d.value,
          d.limit,
          hinge ? "hinge angle" : "angles");
    case Refusal::kAnglesUncertain:
      return fmt::format(
          "the angles are not pinned: their stated uncertainty is {:.1f} deg (limit {:.1f}): the "
          "carrying angle varies by {:.1f} deg (std) over the recording, which no elbow does (a "
          "wrong answer, or orientations far off)",
          d.value,
          d.limit,
          d.Number("carrying_std_deg"));
    case Refusal::kNotAHinge:
      return fmt::format(
          "not a hinge: the axis seen from the two sensors is {:.1f} deg apart (RMS; limit {:.1f} "
          "deg): the joint turns about more than one axis",
          d.value,
          d.limit);
    case Refusal::kHingeNotTurning:
      return fmt::format(
          "the hinge angle hardly varies (circular spread {:.1f} deg, at least {:.1f}): its axis "
          "is not identifiable",
          d.value,
          d.limit);
    case Refusal::kHeadingUnobservable:
      return HeadingUnobservableMessage(d);
  }
  return RefusalName(refusal);
}

}  // namespace

std::string RefusalMessage(Refusal refusal,
                           const RefusalDetail& detail,
                           JointModel model,
                           Frontend frontend) {
  return RenderOptions(MessageWithTokens(refusal, detail, model == JointModel::kHinge), frontend);
}

std::string RefusalMessage(const CalibrationResult& c, JointModel model, Frontend frontend) {
  if (c.usable()) return {};
  std::string message = RefusalMessage(c.refusal, c.refusal_detail, model, frontend);
  if (c.as_hinge.refused())
    message += "; as a hinge: " +
               RefusalMessage(c.as_hinge.refusal, c.as_hinge.detail, JointModel::kHinge, frontend);
  return message;
}

}  // namespace elbowcal
