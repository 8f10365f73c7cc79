// The axes refined with delta(t) from the heading smoother (estimator/heading_smoother.h): jointly
// at a smoother fit's model, or alone with delta(t) fixed. Used by the pipeline; not installed.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "estimator/heading_smoother.h"
#include "estimator/joint_constraint.h"

namespace elbowcal::internal {

// Gauss-Newton on the axes and delta(t) together, at the rate-change intensity q and the jumps
// of a smoother's fit (sigma_rad_s: its noise std): the smoother's state with the four axis
// parameters' steps appended as constant states, so that each pass is one joint step (the
// alternation of RefineAxes and SmoothHeading moves the axes by about a third of their remaining
// error per round, where a change of the axes is partly taken up by delta). delta_rad (per
// sample) is the start and the result. Returns the final cost [nats]; *converged (optional): a
// pass lowered it by less than 1e-6 relatively, or no step along the last direction lowered it.
double RefineJointly(const ConstraintData& d,
                     const HeadingSmootherParams& params,
                     double q_rad2_s3,
                     const std::vector<double>& jump_t_rel_s,
                     double sigma_rad_s,
                     int iterations,
                     Eigen::Vector3d* j1_S1,
                     Eigen::Vector3d* j2_S2,
                     std::vector<double>* delta_rad,
                     bool* converged = nullptr);

// Gauss-Newton on the four axis parameters (spherical, eqs. 6 and 7) with delta(t) per sample
// held fixed: the axes' half of the alternation with SmoothHeading. Returns the final cost;
// *converged (optional): the last step was below 1e-10 rad or decreased the cost by less than
// 1e-12 relatively.
double RefineAxes(const ConstraintData& d,
                  const std::vector<double>& delta_rad,
                  int iterations,
                  Eigen::Vector3d* j1_S1,
                  Eigen::Vector3d* j2_S2,
                  bool* converged = nullptr);

}  // namespace elbowcal::internal
