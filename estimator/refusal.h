// Why an answer is refused, as data: the refusal's kind, the case within it the data show, and
// the numbers that decided it. The estimator writes no prose: each front end makes the words
// from these (frontend/refusal_messages.h), and result.json carries the data themselves.
#pragma once

#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace elbowcal {

// Most specific first.
enum class Refusal {
  kNone,                  // usable
  kTooShort,              // duration or samples below the minimum
  kNotMoving,             // neither hinge excited
  kImplausibleCarrying,   // |carrying angle| outside the accepted range (near 90: j1 || j2)
  kConstraintDoesNotFit,  // residual above both limits
  kFlexionOnly,           // PS not excited: j2 not identifiable
  kPronationOnly,         // FE not excited: j1 not identifiable
  kIllConditioned,        // sigma_min / sigma_max below the limit
  kNotConverged,          // the solver did not converge
  kConvention,            // gyro and orientations disagree: a convention mistake (Finding)
  kSensorsOffsetInTime,   // the two sensors' samples seem offset in time
  kExchangedSensors,      // the reference angles agree with the sensors exchanged
  kReferenceMistake,      // the reference angles in radians, offset in time, or far off
  kAxisSpread,            // the jackknife axis spread above the limit
  kHeadingNotFollowed,    // delta(t) misses the heading turns the orientations make
  kAnglesUncertain,       // the angles' stated uncertainty above the limit
  // the hinge model's (hinge.h)
  kNotAHinge,            // the axis seen from the two sensors differs by more than the limit
  kHingeNotTurning,      // the hinge angle hardly varies: its axis is not identifiable
  kHeadingUnobservable,  // the hinge axis near the vertical, or its mirror answer fits as well
};
// The refusal's name in result.json and Python ("too_short", "implausible_carrying_angle", ...;
// "none" for kNone).
const char* RefusalName(Refusal refusal);

// Which of a refusal's cases the data show, where it has several; kNone for the others.
enum class Finding {
  kNone,
  // kIllConditioned: what the weakest direction of the Jacobian mostly moves
  kWeakestJ1,
  kWeakestJ2,
  kWeakestHeading,
  // kConvention: the convention mistake that explains the disagreement, or none does
  kNoConventionExplains,   // the orientations do not integrate the gyro
  kQuaternionsXyzw,        // stored as x, y, z, w
  kQuaternionsConjugated,  // earth-to-sensor
  kGyroInDegS,
  kGyroInEarthFrame,
  kTimeInMilliseconds,
  kTimeInMicroseconds,
  // kReferenceMistake
  kReferenceInRadians,
  kReferenceOffsetInTime,
  kReferenceOtherConvention,  // far off although the constraint fits
  // kHeadingUnobservable (hinge)
  kHingeAxisNearVertical,
  kHingeMirrorFitsAsWell,
};
// Its name in result.json ("weakest_j1", "quaternions_xyzw", ...; "none" for kNone).
const char* FindingName(Finding finding);

// What a refusal is about, as numbers: the measured quantity (`value`, named by `quantity`, with
// its unit in the name) and the limit it crossed (`limit`; a range's ends in `limit` and
// `limit_high`), NaN where a refusal has no such number; the case (`finding`); and the other
// numbers that describe it (`numbers`, named with their units: "samples", "rms_fe_rate_deg_s",
// ...), the same in result.json.
struct RefusalDetail {
  std::string quantity;  // e.g. "carrying_angle_deg", "axis_spread_deg", "duration_s"
  double value = std::numeric_limits<double>::quiet_NaN();
  double limit = std::numeric_limits<double>::quiet_NaN();
  double limit_high = std::numeric_limits<double>::quiet_NaN();
  Finding finding = Finding::kNone;
  std::vector<std::pair<std::string, double>> numbers = {};

  // the number named `name`; NaN where there is none
  double Number(std::string_view name) const;
};

// A refusal with its detail (where a step returns one, or none: kNone).
struct Verdict {
  Refusal refusal = Refusal::kNone;
  RefusalDetail detail;
  bool refused() const { return refusal != Refusal::kNone; }
};

// Refusals that low-passing the constraint's gyros may cure: those a sensor moving on its
// segment (a soft mount) causes, and the heading models' (whose choices the low-passed residuals
// inform better); the others are about the data or the motion, not the mount.
bool LowpassMayHelp(Refusal refusal);

// Refusals of the elbow model that the hinge model may answer (joint auto): those of a
// degenerate 2-DoF fit, as when only one hinge moves.
bool HingeMayAnswer(Refusal refusal);

}  // namespace elbowcal
