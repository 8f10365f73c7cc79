#include "estimator/refusal.h"

namespace elbowcal {

const char* RefusalName(Refusal refusal) {
  switch (refusal) {
    case Refusal::kNone:
      return "none";
    case Refusal::kTooShort:
      return "too_short";
    case Refusal::kNotMoving:
      return "not_moving";
    case Refusal::kImplausibleCarrying:
      return "implausible_carrying_angle";
    case Refusal::kConstraintDoesNotFit:
      return "constraint_does_not_fit";
    case Refusal::kFlexionOnly:
      return "flexion_only";
    case Refusal::kPronationOnly:
      return "pronation_only";
    case Refusal::kIllConditioned:
      return "ill_conditioned";
    case Refusal::kNotConverged:
      return "not_converged";
    case Refusal::kConvention:
      return "convention";
    case Refusal::kSensorsOffsetInTime:
      return "sensors_offset_in_time";
    case Refusal::kExchangedSensors:
      return "exchanged_sensors";
    case Refusal::kReferenceMistake:
      return "reference_mistake";
    case Refusal::kAxisSpread:
      return "axis_spread";
    case Refusal::kHeadingNotFollowed:
      return "heading_not_followed";
    case Refusal::kAnglesUncertain:
      return "angles_uncertain";
    case Refusal::kNotAHinge:
      return "not_a_hinge";
    case Refusal::kHingeNotTurning:
      return "hinge_not_turning";
    case Refusal::kHeadingUnobservable:
      return "heading_unobservable";
  }
  return "unknown";
}

bool LowpassMayHelp(Refusal refusal) {
  switch (refusal) {
    case Refusal::kImplausibleCarrying:
    case Refusal::kConstraintDoesNotFit:
    case Refusal::kIllConditioned:
    case Refusal::kNotConverged:
    case Refusal::kAxisSpread:
    case Refusal::kHeadingNotFollowed:
    case Refusal::kAnglesUncertain:
      return true;
    default:
      return false;
  }
}

bool HingeMayAnswer(Refusal refusal) {
  switch (refusal) {
    case Refusal::kImplausibleCarrying:
    case Refusal::kFlexionOnly:
    case Refusal::kPronationOnly:
    case Refusal::kIllConditioned:
    case Refusal::kNotConverged:
    case Refusal::kAxisSpread:
    case Refusal::kAnglesUncertain:
      return true;
    default:
      return false;
  }
}

const char* FindingName(Finding finding) {
  switch (finding) {
    case Finding::kNone:
      return "none";
    case Finding::kWeakestJ1:
      return "weakest_j1";
    case Finding::kWeakestJ2:
      return "weakest_j2";
    case Finding::kWeakestHeading:
      return "weakest_heading";
    case Finding::kNoConventionExplains:
      return "no_convention_explains";
    case Finding::kQuaternionsXyzw:
      return "quaternions_xyzw";
    case Finding::kQuaternionsConjugated:
      return "quaternions_conjugated";
    case Finding::kGyroInDegS:
      return "gyro_in_deg_s";
    case Finding::kGyroInEarthFrame:
      return "gyro_in_earth_frame";
    case Finding::kTimeInMilliseconds:
      return "time_in_milliseconds";
    case Finding::kTimeInMicroseconds:
      return "time_in_microseconds";
    case Finding::kReferenceInRadians:
      return "reference_in_radians";
    case Finding::kReferenceOffsetInTime:
      return "reference_offset_in_time";
    case Finding::kReferenceOtherConvention:
      return "reference_other_convention";
    case Finding::kHingeAxisNearVertical:
      return "hinge_axis_near_vertical";
    case Finding::kHingeMirrorFitsAsWell:
      return "hinge_mirror_fits_as_well";
  }
  return "unknown";
}

double RefusalDetail::Number(std::string_view name) const {
  for (const auto& [n, v] : numbers)
    if (n == name) return v;
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace elbowcal
