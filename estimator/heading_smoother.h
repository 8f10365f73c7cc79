// The heading offset delta(t) with the axes fixed, as it is indoors: wandering at tens of deg/s
// and jumping by tens of degrees within a fraction of a second (beyond the seed, whose section 2.4
// fits windowed lines). Cost linear in the number of samples.
//
// With the axes fixed every sample's residual is a first-order trigonometric polynomial in delta
// (FixedAxesResidual): e_k(delta) = alpha_k + beta_k cos(delta) + gamma_k sin(delta). delta is the
// first component of a state-space model on blocks of block_s seconds:
//
//   x_b = [delta_b, rate_b],   x_{b+1} = F_b x_b + w_b,   F_b = [1 h; 0 1],  h = t_{b+1} - t_b
//   w_b ~ N(0, q [h^3/3  h^2/2; h^2/2  h])      a white-noise change of the rate [q: rad^2/s^3]
//         + N(0, diag(jump_std^2, 0))           at a block where the path search found a jump
//   0 = e_k(delta_b + rate_b (t_k - t_b)) + n_k,   n_k ~ N(0, sigma^2), every sample k of block b
//   s = u_k . Rz(delta) v2_k + m_k,                 m_k ~ N(0, n_b carrying_std^2)   (optional)
// (the second: the carrying angle beta of a 2-DoF joint is constant, so s = sin(beta) is a third
// state without process noise, estimated with delta; one observation per block)
//
// q = 0 without jumps is the seed's line delta = a t + b. The estimate is found in three steps:
// 1. a global path: Viterbi over delta on a grid, each block's cost a 3 x 3 quadratic form in
//    [1 cos sin], each transition min(step^2 / (2 tau^2), jump_cost), so that neither a branch of
//    the periodic cost nor a jump is missed;
// 2. the iterated Kalman (Rauch-Tung-Striebel) smoother linearized around that path, i.e.
//    Gauss-Newton on the maximum a posteriori problem, for each q of a grid, with and without the
//    path's jumps; sigma^2 is re-estimated from each fit's residuals;
// 3. the marginal likelihood of each (q, jumps) from the filter's innovations, scaled to the
//    effective number of independent residuals, chooses: from q = 0 without jumps up, a richer
//    model replaces the current one only on strong evidence.
#pragma once

#include <vector>

#include "estimator/joint_constraint.h"

namespace elbowcal {

struct HeadingSmootherParams {
  double block_s = 0.1;           // delta is a line within blocks of this length [s]
  int grid_states = 120;          // Viterbi grid over delta (3 deg)
  double path_rate_deg_s = 50.0;  // the path search's typical rate (tau = rate * block_s)
  double path_jump_cost = 40.0;   // the path search's cost of a jump [nats]
  double jump_std_deg = 90.0;     // prior std of a jump's size
  double jump_margin_s = 0.5;     // no jump is modelled this close to either end [s]
  // a modelled jump is tested on the blocks within this of it (where that is less than a quarter of
  // the recording), so that the tests' cost does not grow with the recording's length [s]
  double jump_test_window_s = 20.0;
  // the carrying angle is constant (a 2-DoF joint): u . Rz(delta) v2 = sin(beta) per block, with
  // this std [deg] (beta estimated with delta; the path search takes its path's median); 0: the
  // constraint alone. It tells the two branches of the periodic cost apart, and holds delta
  // where the arm is still.
  double carrying_std_deg = 3.0;
  // rate-change intensities tried [rad^2/s^3]: 0 (the line) to fast indoor wandering
  std::vector<double> q_grid = {0.0, 1e-4, 1e-3, 1e-2, 1e-1, 1.0};
  int iterations = 4;          // Gauss-Newton (iterated smoother) passes per model
  double cv_segment_s = 2.0;   // cross-validation segments (alternately held out) [s]
  double cv_tolerance = 0.02;  // the simplest model whose score is within this of the best
  double cv_stop = 0.1;        // larger q are not tried past two scoring this much above the best
  bool allow_jumps = true;     // jumps of the path search are tried
  bool jumps_only = false;     // where there are jumps, the models without them are not tried
  bool allow_wander = true;    // q > 0 is tried
  double fixed_q = -1.0;       // >= 0: this q alone (with the jumps, if allowed)
  bool search_path = true;     // false (with a start): the start is the path, no search

  // throws std::invalid_argument naming the field
  void Validate() const;
};

struct HeadingSmootherResult {
  std::vector<double> delta_rad;     // per sample, continuous (unwrapped)
  double q_rad2_s3 = 0;              // the chosen rate-change intensity
  std::vector<double> jump_t_rel_s;  // blocks where a jump is modelled (t_rel, ConstraintData)
  // the jumps the path (or the start) offered, modelled or not: where a later fit with better
  // axes may find that they pay for themselves
  std::vector<double> candidate_jump_t_rel_s;
  double sigma_rad_s = 0;           // residual noise std of the fit
  double cv_cost = 0;               // its cross-validation score [rad^2/s^2]
  double effective_parameters = 0;  // sum over blocks of data information x posterior variance
  double cost = 0;                  // sum of squared residuals [rad^2/s^2]
  // every model tried: q, jumps used, cross-validation score
  struct Tried {
    double q_rad2_s3;
    bool jumps;
    double cv_cost;
  };
  std::vector<Tried> tried;
};

// start_delta_rad (per sample, optional): a first guess the path search is not needed for
// (the line, say); it is compared with the path and the better start kept. start_jumps_t_rel_s:
// the start's jumps (a previous fit's jump_t_rel_s); without them, the start's steps beyond the
// path search's smooth range are its jumps.
HeadingSmootherResult SmoothHeading(const ConstraintData& d,
                                    const FixedAxesResidual& f,
                                    const HeadingSmootherParams& params = {},
                                    const std::vector<double>& start_delta_rad = {},
                                    const std::vector<double>& start_jumps_t_rel_s = {});

// The constraint's cost with delta free in every block (the minimum over the grid per block,
// summed): how well a pair of axes can fit whatever delta(t) does. Compares starts cheaply.
double ProfileCost(const ConstraintData& d,
                   const FixedAxesResidual& f,
                   const HeadingSmootherParams& params = {});

}  // namespace elbowcal
