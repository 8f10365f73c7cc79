// Joint angles, section 2.5 of the seed.
//
// Segment-to-sensor orientations from the axes, eqs. (11), (12): the shortest rotations
//   q_S1B1 = (acos(ez . j1), ez x j1),  q_S2B2 = (acos(ey . j2), ey x j2)
// put the ISB joint axes on B1's z and B2's y. With q_E1S2 = Rz(delta) q_E2S2 (section 2.4), the
// relative segment orientation is eq. (13)
//   q_B1B2 = (q_E1S1 q_S1B1)^-1 q_E1S2 q_S2B2,
// whose z-x'-y'' Euler angles are FE alpha, carrying beta and PS gamma. alpha and gamma have an
// unknown zero point (the sensors' placement about the axes): with reference angles alpha_r,
// gamma_r at sample t_r, eqs. (14), (15) rotate B1 about z by alpha_0 - alpha_r and B2 about y by
// gamma_r - gamma_0. Without reference angles the zero point is the neutral pose that the shortest
// rotations (11), (12) define: alpha = gamma = 0 where B1's and B2's frames coincide, which is a
// placement-dependent pose, not anatomical extension.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "common/recording.h"
#include "common/rotation.h"
#include "estimator/refusal.h"

namespace elbowcal {

// The segment-to-sensor orientations of eqs. (11), (12) for axes j1_S1, j2_S2, and the elbow's
// z-x'-y'' angles from them by eq. (13) for one sample's orientations and heading offset.
struct SegmentAlignment {
  Eigen::Quaterniond q_S1B1 = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond q_S2B2 = Eigen::Quaterniond::Identity();
  static SegmentAlignment FromAxes(const Eigen::Vector3d& j1_S1, const Eigen::Vector3d& j2_S2);
  // q_B1B2, eq. (13)
  Eigen::Quaterniond Relative(const Eigen::Quaterniond& q_E1S1,
                              const Eigen::Quaterniond& q_E2S2,
                              double delta_rad) const;
  EulerZXY Angles(const Eigen::Quaterniond& q_E1S1,
                  const Eigen::Quaterniond& q_E2S2,
                  double delta_rad) const {
    return EulerZXYFromQuaternion(Relative(q_E1S1, q_E2S2, delta_rad));
  }
};

struct JointAngles {
  std::vector<double> fe_deg, carrying_deg, ps_deg;
  bool zeroed_from_reference = false;  // eqs. (14), (15) applied
  // the segment-to-sensor orientations used
  Eigen::Quaterniond q_S1B1 = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond q_S2B2 = Eigen::Quaterniond::Identity();
};

// zero_index: the sample t_r whose reference angles set the zero point; ignored (neutral pose)
// when the recording has no reference angles or use_reference is false.
JointAngles ComputeJointAngles(const Recording& rec,
                               const Eigen::Vector3d& j1_S1,
                               const Eigen::Vector3d& j2_S2,
                               const std::vector<double>& delta_rad,
                               bool use_reference = true,
                               size_t zero_index = 0);

// The four sign-equivalent solutions (+-j1, +-j2) fit the constraint equally. This picks one:
// with reference angles, the signs whose angles (zeroed at zero_index) agree best with them;
// without, anatomy: a positive carrying angle (j1 . j2 > 0 in the common earth frame) and, for the
// remaining common sign, an upper arm that on average hangs (its proximal axis, estimated from
// gravity perpendicular to j1, points up) with the forearm's proximal axis j2 on the flexion side
// of it (mean cos(FE) towards extension). The last rule is weak: flipping both axes maps FE alpha
// to 180 deg - alpha, and with the shoulder flexed the gravity estimate of the upper arm's axis is
// off by the flexion (README: measured success rates). `how` says which rule decided.
struct AxisSigns {
  double s1 = 1, s2 = 1;  // multiply j1, j2 by these
  std::string how;
  // with reference angles: the RMS of the FE and PS errors against them at these signs [deg]
  // (over at most 2000 of the samples that have them); NaN without
  double reference_rms_deg = std::numeric_limits<double>::quiet_NaN();
};
// The hanging-arm rule's evidence for the common sign of (j1, j2), summed sample by sample so
// that the offline rule (the whole recording) and the online one (every sample so far) are one:
// the upper arm's "up" in S1 (R_E1S1^T e_z) and the forearm's proximal axis in S1
// (R_E1S1^T Rz(delta) R_E2S2 j2). FE alpha is the angle from y_B1 (up, perpendicular to j1) to
// the forearm's axis about j1; flipping both axes maps alpha to 180 deg - alpha, and the rule
// keeps the sign with alpha nearer extension on average.
struct HangingArmVote {
  Eigen::Vector3d up_S1 = Eigen::Vector3d::Zero();
  Eigen::Vector3d forearm_S1 = Eigen::Vector3d::Zero();
  size_t count = 0;

  void Add(const Eigen::Matrix3d& R_E1S1, const Eigen::Vector3d& j2_in_S1) {
    up_S1 += R_E1S1.transpose().col(2);
    forearm_S1 += j2_in_S1;
    ++count;
  }
  // +1: keep the signs, -1: flip both, 0: undetermined (the upper arm's up, perpendicular to
  // j1, averages below a fifth of a unit vector: the arm does not hang on average)
  int CommonSign(const Eigen::Vector3d& j1_S1) const;
  // how decisive the vote is: the forearm's mean along the upper arm's up perpendicular to j1
  // (in [-1, 1]; its sign CommonSign's where that is not 0)
  double Margin(const Eigen::Vector3d& j1_S1) const;
};

AxisSigns ResolveAxisSigns(const Recording& rec,
                           const Eigen::Vector3d& j1_S1,
                           const Eigen::Vector3d& j2_S2,
                           const std::vector<double>& delta_rad,
                           size_t zero_index = 0);

// With reference angles, the two sensors exchanged (the forearm's signals in sensor 1's columns):
// the reversed chain is a 2-DoF joint of the same form (j1 and j2 exchanged, delta negated), so
// the constraint fits as well, and only the reference angles tell. Given the signs' RMS against
// them (signs.reference_rms_deg), the RMS of the exchanged chain's angles, when the angles
// disagree by more than 5 deg RMS and the exchanged ones agree three times better (NaN
// otherwise: no exchange named).
double ExchangedSensorsRms(const Recording& rec,
                           const AxisSigns& signs,
                           const Eigen::Vector3d& j1_S1,
                           const Eigen::Vector3d& j2_S2,
                           const std::vector<double>& delta_rad,
                           size_t zero_index = 0);

// Reference angles in radians where degrees are read (columns named fe_deg holding radians,
// say): the zero point then comes from values 57 times too small, and every angle is off by a
// constant. The signature: the angles (zeroed at the reference) move about 57 times as much as
// the reference does. Returns the ratio of their spreads over an even spread of at most 2000 of
// the samples with reference angles (FE and PS pooled: the root sum of their standard
// deviations' squares) when it is between 30 and 110, the angles move by more than 10 deg and
// those reference angles are all within +-pi; NaN otherwise. *angles_std_deg,
// *reference_std_deg (optional): the spreads.
double ReferenceInRadiansRatio(const Recording& rec,
                               const JointAngles& angles,
                               double* angles_std_deg = nullptr,
                               double* reference_std_deg = nullptr);

// The mistakes in the reference angles that the angles show, offline and online alike; each is
// a reason to refuse the answer, the zero point having come from the reference. kNone where none
// is named.
// ExchangedSensorsVerdict, before the signs are applied: the two sensors exchanged
// (ExchangedSensorsRms), or the reference's fe_deg and ps_deg exchanged, which look the same (the
// reversed chain's FE is about j2).
Verdict ExchangedSensorsVerdict(const Recording& rec,
                                const AxisSigns& signs,
                                const Eigen::Vector3d& j1_S1,
                                const Eigen::Vector3d& j2_S2,
                                const std::vector<double>& delta_rad,
                                size_t zero_index = 0);
// ReferenceMistakeVerdict, on the angles at those signs (reference_rms_deg: theirs,
// AxisSigns::reference_rms_deg): the reference in radians (ReferenceInRadiansRatio); its clock
// offset from the IMUs', where the disagreement's spread (FE and PS pooled) falls to a third at
// some lag within 2 s and the angles are more than 20 deg RMS from the reference or that spread
// is above 10 deg (dt: the sample period where it is constant, else 0: no lag scanned); else,
// more than 20 deg RMS from it, another convention or a wrong answer. (Rigid mounts on real data
// disagree by 3 to 7 deg, the simulator's sweeps by at most 10.)
Verdict ReferenceMistakeVerdict(const Recording& rec,
                                const JointAngles& angles,
                                double reference_rms_deg,
                                double dt);

// The reference's clock against the IMUs' that the answer's angles show (a motion-capture
// system's latency, a logger's buffering): the lag within max_lag_s at which the angles'
// difference from the reference that much later (interpolated between samples) spreads least,
// FE and PS pooled (RMS about the mean), to a fraction of a sample (the vertex of a parabola
// through the best whole lag and its neighbours), with that spread there and at no lag [deg].
// Positive: the reference runs late. Meaningful where the angles' signs and zero point come from
// the reference (JointAngles::zeroed_from_reference); NaN where the recording has no reference
// or dt (its constant sample period) is 0. The stated uncertainty knows nothing of it, and a
// comparison with the reference as recorded adds it to the error: at 100 deg/s of joint rate
// one 25 ms sample is 2.5 deg.
struct ReferenceClock {
  double lag_s = std::numeric_limits<double>::quiet_NaN();
  double spread_at_zero_deg = std::numeric_limits<double>::quiet_NaN();
  double spread_at_lag_deg = std::numeric_limits<double>::quiet_NaN();
};
ReferenceClock EstimateReferenceClock(const Recording& rec,
                                      const JointAngles& angles,
                                      double dt,
                                      double max_lag_s = 0.25);

}  // namespace elbowcal
