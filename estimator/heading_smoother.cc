#include "estimator/heading_smoother.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/recording.h"
#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/internal/heading_blocks.h"
#include "estimator/internal/kernels.h"

namespace elbowcal {

// the smoother's parts (estimator/internal/heading_blocks.h)
using namespace internal;

void HeadingSmootherParams::Validate() const {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("heading smoother: " + field + " " + why);
  };
  if (!(block_s > 0)) fail("block_s", "must be > 0");
  if (grid_states < 8 || grid_states > 0x7fff) fail("grid_states", "must be in [8, 32767]");
  if (!(path_rate_deg_s > 0)) fail("path_rate_deg_s", "must be > 0");
  if (!(path_jump_cost > 0)) fail("path_jump_cost", "must be > 0");
  if (!(jump_std_deg > 0)) fail("jump_std_deg", "must be > 0");
  if (!(jump_margin_s >= 0)) fail("jump_margin_s", "must be >= 0");
  if (!(jump_test_window_s > 0)) fail("jump_test_window_s", "must be > 0");
  if (iterations < 1) fail("iterations", "must be >= 1");
  if (!(carrying_std_deg >= 0)) fail("carrying_std_deg", "must be >= 0");
  if (!(cv_stop >= 0)) fail("cv_stop", "must be >= 0");
  if (q_grid.empty() && fixed_q < 0) fail("q_grid", "must not be empty");
  for (double q : q_grid)
    if (!(q >= 0)) fail("q_grid", "values must be >= 0");
}

namespace {

// SmoothHeading's model selection, step by step (estimator/heading_smoother.h): the path
// (SearchPath), the models of the delta wander q with and without the path's jumps scored by
// cross-validation (ChooseModel), then each jump of the chosen model tested (TestJumps).
class ModelSelection {
 public:
  ModelSelection(const ConstraintData& d,
                 const FixedAxesResidual& f,
                 const HeadingSmootherParams& p)
      : d_(d),
        f_(f),
        p_(p),
        b_(MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p))),
        nb_(b_.size()),
        problem_{d, f, p, CarryingPrior{}, 0.0, 1.0} {
    if (p.carrying_std_deg > 0) problem_.carrying.var = std::pow(p.carrying_std_deg * kDegToRad, 2);
  }

  // 1. The path over the blocks: the path search's, or the start where it fits better (or
  // where no search is asked for), with the noise variance inflated for the residuals'
  // correlation and the carrying angle's first value.
  void SearchPath(const std::vector<double>& start_delta, const std::vector<double>& start_jumps);
  // 2. Each (q, jumps), from the simplest up, scored by two-fold cross-validation; the simplest
  // model within cv_tolerance of the best score is chosen.
  void ChooseModel();
  // 3. Each jump of the chosen model must pay for itself and be a step of the heading.
  void TestJumps();
  HeadingSmootherResult Result() const;

 private:
  struct Model {
    double q;
    bool jumps;
    double cv;
    SmootherRun run;  // the fit on all blocks, which the folds start from
  };
  // a jump's test window: the blocks within jump_test_window_s of it, or the whole recording
  struct Window {
    size_t lo = 0, hi = 0;  // blocks, inclusive
    bool whole = true;
    Blocks blocks;  // lo to hi (empty where whole)
  };

  double ResidualCorrelation(const std::vector<double>& delta_per_block, double* mean_e2) const;
  std::vector<Vec3> StatesFrom(const std::vector<double>& delta_per_block, double sin_beta) const;
  double SinBetaOf(const std::vector<double>& delta_per_block) const;
  Path StartPath(const std::vector<double>& start_delta,
                 const std::vector<double>& start_jumps) const;
  std::vector<double> QGrid() const;
  // a group of models: all q without jumps, or with them
  void ScoreGroup(bool with_jumps,
                  const std::vector<double>& qs,
                  bool compare,
                  const std::vector<Vec3>& x0,
                  const std::vector<Linearized>& lin0,
                  double* q_best_plain);
  const std::vector<Linearized>* AtRun();
  Window WindowOf(size_t first, size_t last) const;
  SmootherRun RunOn(const Window& w,
                    const std::vector<Vec3>& x,
                    const std::vector<bool>& jumps,
                    int iterations,
                    bool from_run);
  double CurrentNats(const Window& w, int iterations);
  void Accept(const Window& w, SmootherRun&& local);
  void DropJumpsThatDoNotPay(const std::vector<std::pair<size_t, size_t>>& events);
  void TestJumpSteps(const std::vector<std::pair<size_t, size_t>>& events);

  const ConstraintData& d_;
  const FixedAxesResidual& f_;
  const HeadingSmootherParams& p_;
  const Blocks b_;
  const size_t nb_;
  SmootherProblem problem_;  // carrying angle, noise variance and inflation: from the path
  Path path_;
  std::vector<bool> candidates_;  // the path's jumps, before the tests
  bool have_jumps_ = false;
  std::vector<Model> models_;
  size_t chosen_ = 0;
  SmootherRun run_;     // the chosen model's fit, then the tests'
  bool refit_ = false;  // a window's change was accepted: the whole recording is fitted again
};

// The residuals of smooth motion are correlated from sample to sample (inclination errors,
// soft tissue): from a path's residuals, the lag-one correlation rho, whose variance inflation
// (1 + rho) / (1 - rho) makes n correlated residuals count as the n (1 - rho) / (1 + rho)
// independent ones they are worth.
double ModelSelection::ResidualCorrelation(const std::vector<double>& delta_per_block,
                                           double* mean_e2) const {
  double ee = 0, lag = 0, prev = 0;
  for (size_t i = 0; i < nb_; ++i) {
    const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
    for (size_t k = b_.begin[i]; k < b_.begin[i + 1]; ++k) {
      double e, de;
      EvaluateCS(f_, k, c, sn, &e, &de);
      ee += e * e;
      if (k > 0) lag += e * prev;
      prev = e;
    }
  }
  *mean_e2 = ee / d_.size();
  return std::clamp(ee > 0 ? lag / ee : 0.0, 0.0, 0.99);
}

// linearization points from a path (rates by central differences) and a carrying angle
std::vector<Vec3> ModelSelection::StatesFrom(const std::vector<double>& delta_per_block,
                                             double sin_beta) const {
  std::vector<Vec3> x(nb_);
  for (size_t i = 0; i < nb_; ++i) {
    const size_t lo = i > 0 ? i - 1 : i, hi = i + 1 < nb_ ? i + 1 : i;
    const double rate =
        hi > lo ? (delta_per_block[hi] - delta_per_block[lo]) / (b_.t[hi] - b_.t[lo]) : 0.0;
    x[i] = Vec3(delta_per_block[i], rate, sin_beta);
  }
  return x;
}

// the carrying angle of a path: the median of u . Rz(delta) v2 over its samples
double ModelSelection::SinBetaOf(const std::vector<double>& delta_per_block) const {
  std::vector<double> v(d_.size());
  for (size_t i = 0; i < nb_; ++i) {
    const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
    for (size_t k = b_.begin[i]; k < b_.begin[i + 1]; ++k) {
      double e, de, h, dh;
      EvaluateCS(f_, k, c, sn, &e, &de, &h, &dh);
      v[k] = h;
    }
  }
  return Median(std::move(v));
}

// the start per block, with its own jumps: steps beyond the path search's smooth range
Path ModelSelection::StartPath(const std::vector<double>& start_delta,
                               const std::vector<double>& start_jumps) const {
  const size_t n = d_.size();
  const double tau = PathTau(p_);
  Path start;
  start.delta.resize(nb_);
  start.jump.assign(nb_, false);
  for (size_t i = 0; i < nb_; ++i) start.delta[i] = start_delta[std::min(b_.begin[i], n - 1)];
  if (start_jumps.empty()) {
    for (size_t i = 1; i < nb_; ++i)
      start.jump[i] = std::abs(start.delta[i] - start.delta[i - 1]) > 3 * tau;
  }
  MarkJumpBlocks(b_, start_jumps, &start.jump);
  return start;
}

void ModelSelection::SearchPath(const std::vector<double>& start_delta,
                                const std::vector<double>& start_jumps) {
  CarryingPrior& carrying = problem_.carrying;
  const bool have_start = start_delta.size() == d_.size();
  Path start;
  if (have_start) start = StartPath(start_delta, start_jumps);
  double inflation = 1.0;
  if (have_start && !p_.search_path) {
    double mean_e2;
    const double rho = ResidualCorrelation(start.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    path_ = start;
    path_.sigma2 = mean_e2 * inflation;
    carrying.sin_beta = SinBetaOf(path_.delta);
  } else {
    // the blocks' own minima first: their residuals' correlation inflates the variance the
    // path is then searched with
    path_ = ViterbiPath(b_, p_, 0.0, {}, true);
    double mean_e2;
    const double rho = ResidualCorrelation(path_.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    const double sigma2 = path_.sigma2 * inflation;
    // the path from the constraint alone, whose carrying angle (its median: a wrong branch or a
    // false jump over a minority of the samples does not move it) then enters the search
    path_ = ViterbiPath(b_, p_, sigma2, {});
    // the residual correlation again, now from a continuous path (the blocks' own minima jump
    // between branches where the data are ambiguous, which correlates their residuals)
    const double floor = path_.sigma2 / inflation;
    const double rho_path = ResidualCorrelation(path_.delta, &mean_e2);
    inflation = (1 + rho_path) / (1 - rho_path);
    const double sigma2_path = floor * inflation;
    path_.sigma2 = sigma2_path;
    if (carrying.on()) {
      carrying.sin_beta = SinBetaOf(path_.delta);
      path_ = ViterbiPath(b_, p_, sigma2_path, carrying);
    }
    if (have_start) {
      // the given start, where it fits better than the path
      double cost_start = 0, cost_path = 0;
      for (size_t i = 0; i < nb_; ++i) {
        cost_start += BlockCost(b_.m[i], std::cos(start.delta[i]), std::sin(start.delta[i]));
        cost_path += BlockCost(b_.m[i], std::cos(path_.delta[i]), std::sin(path_.delta[i]));
      }
      if (cost_start <= cost_path) {
        const double sigma2 = path_.sigma2;
        path_ = start;
        path_.sigma2 = sigma2;
      }
    }
  }
  MarkGapJumps(d_, b_, p_.jump_margin_s, &path_.jump);
  // (the carrying angle's first value: the path's; the smoother then estimates it with delta)
  if (carrying.on()) carrying.sin_beta = SinBetaOf(path_.delta);
  problem_.sigma2 = path_.sigma2;
  problem_.inflation = inflation;
  have_jumps_ =
      p_.allow_jumps && std::find(path_.jump.begin(), path_.jump.end(), true) != path_.jump.end();
  candidates_ = path_.jump;
}

std::vector<double> ModelSelection::QGrid() const {
  if (p_.fixed_q >= 0) return {p_.fixed_q};
  std::vector<double> qs;
  for (double q : p_.q_grid)
    if (q == 0 || p_.allow_wander) qs.push_back(q);
  std::sort(qs.begin(), qs.end());
  return qs;
}

void ModelSelection::ScoreGroup(bool with_jumps,
                                const std::vector<double>& qs,
                                bool compare,
                                const std::vector<Vec3>& x0,
                                const std::vector<Linearized>& lin0,
                                double* q_best_plain) {
  // the score over q has one minimum: once two q in a row past the group's best score
  // more than cv_stop above it, q further on are not tried. Without the jumps q rises from 0;
  // with them it falls from the best q without them, as q beyond it are not tried: without the
  // jumps the rate must also follow the steps, so the q they need is no larger (and a large q
  // with jumps fits the noise)
  std::vector<double> group_qs = qs;
  if (with_jumps) {
    std::erase_if(group_qs, [&](double q) { return q > *q_best_plain; });
    std::reverse(group_qs.begin(), group_qs.end());
  }
  // two folds over segments of cv_segment_s: the residuals of the held-out half at the delta(t)
  // the other half predicts there. Residuals correlated over less than a segment (inclination
  // errors, soft tissue) cannot be fitted by a wiggling delta(t) there, so the score does not
  // reward fitting them, which a likelihood of white residuals would.
  std::vector<char> fold[2] = {std::vector<char>(nb_), std::vector<char>(nb_)};
  for (size_t i = 0; i < nb_; ++i) {
    const long seg = static_cast<long>(std::floor((b_.t[i] - b_.t[0]) / p_.cv_segment_s));
    fold[0][i] = seg % 2 == 0;
    fold[1][i] = seg % 2 == 1;
  }
  const size_t group_begin = models_.size();
  double group_best = std::numeric_limits<double>::infinity();
  int worse = 0;
  for (double q : group_qs) {
    if (worse >= 2) break;
    const std::vector<bool>* jumps = with_jumps ? &path_.jump : nullptr;
    Model m{q,
            with_jumps,
            0.0,
            RunSmoother(problem_, b_, x0, {.q = q, .jumps = jumps, .lin_at_x = &lin0})};
    if (compare) {
      // (from the fit's own last linearization, which is at its estimate)
      for (const std::vector<char>& held : fold)
        m.cv += RunSmoother(problem_,
                            b_,
                            m.run.x,
                            {.q = q,
                             .jumps = jumps,
                             .held_out = &held,
                             .iterations = 2,
                             .lin_at_x = &m.run.lin})
                    .held_out_cost;
    }
    m.run.lin = {};  // not needed further (a model's fit is kept for the choice)
    if (m.cv < group_best) {
      group_best = m.cv;
      if (!with_jumps) *q_best_plain = q;
      worse = 0;
    } else if (m.cv > group_best * (1 + p_.cv_stop)) {
      ++worse;
    }
    models_.push_back(std::move(m));
  }
  // (the models from the simplest up, q rising within each group)
  if (with_jumps) std::reverse(models_.begin() + group_begin, models_.end());
}

void ModelSelection::ChooseModel() {
  const std::vector<double> qs = QGrid();
  // every model's fit starts from the path's states, linearized once
  const std::vector<Vec3> x0 = StatesFrom(path_.delta, problem_.carrying.sin_beta);
  std::vector<Linearized> lin0(nb_);
  Linearize(d_, f_, b_, x0, problem_.carrying, nullptr, false, &lin0);
  double q_best_plain = 0;  // the best q without jumps
  // (scored only where there is a choice; jumps_only: the group with the jumps alone, every q)
  const bool compare = qs.size() > 1 || (have_jumps_ && !p_.jumps_only);
  if (have_jumps_ && p_.jumps_only) q_best_plain = qs.back();
  for (int with_jumps = have_jumps_ && p_.jumps_only ? 1 : 0; with_jumps <= (have_jumps_ ? 1 : 0);
       ++with_jumps)
    ScoreGroup(with_jumps == 1, qs, compare, x0, lin0, &q_best_plain);
  // the best score; then the simplest model within cv_tolerance of it
  double best_cv = std::numeric_limits<double>::infinity();
  for (const Model& m : models_) best_cv = std::min(best_cv, m.cv);
  chosen_ = 0;
  for (size_t i = 0; i < models_.size(); ++i) {
    if (models_[i].cv <= best_cv * (1 + p_.cv_tolerance)) {
      chosen_ = i;
      break;
    }
  }
  run_ = models_[chosen_].run;
}

// the blocks linearized at run_.x, where the tests start (a model's were not kept; a run that
// replaces it brings its own)
const std::vector<Linearized>* ModelSelection::AtRun() {
  if (run_.lin.empty()) {
    run_.lin.resize(nb_);
    Linearize(d_, f_, b_, run_.x, problem_.carrying, nullptr, false, &run_.lin);
  }
  return &run_.lin;
}

ModelSelection::Window ModelSelection::WindowOf(size_t first, size_t last) const {
  Window w;
  const double reach = p_.jump_test_window_s;
  w.lo = std::lower_bound(b_.t.begin(), b_.t.end(), b_.t[first] - reach) - b_.t.begin();
  w.hi = std::upper_bound(b_.t.begin(), b_.t.end(), b_.t[last] + reach) - b_.t.begin() - 1;
  w.whole = 4 * (w.hi - w.lo + 1) >= nb_;
  if (w.whole) {
    w.lo = 0;
    w.hi = nb_ - 1;
  } else {
    w.blocks = SubBlocks(b_, w.lo, w.hi);
  }
  return w;
}

// a run on the window from x (the whole recording's states) with the jumps; from_run: x is
// run_.x, whose linearization is at hand
SmootherRun ModelSelection::RunOn(const Window& w,
                                  const std::vector<Vec3>& x,
                                  const std::vector<bool>& jumps,
                                  int iterations,
                                  bool from_run) {
  const double q = models_[chosen_].q;
  // (a window's slices of them)
  std::vector<Vec3> window_x;
  std::vector<bool> window_jumps;
  std::vector<Linearized> window_lin;
  if (!w.whole) {
    const auto lo = static_cast<std::ptrdiff_t>(w.lo), end = static_cast<std::ptrdiff_t>(w.hi + 1);
    window_x.assign(x.begin() + lo, x.begin() + end);
    window_jumps.assign(jumps.begin() + lo, jumps.begin() + end);
    if (from_run) window_lin.assign(AtRun()->begin() + lo, AtRun()->begin() + end);
  }
  const std::vector<Linearized>* lin = !from_run ? nullptr : w.whole ? AtRun() : &window_lin;
  return RunSmoother(problem_,
                     w.whole ? b_ : w.blocks,
                     w.whole ? x : window_x,
                     {.q = q,
                      .jumps = w.whole ? &jumps : &window_jumps,
                      .iterations = iterations,
                      .lin_at_x = lin,
                      .rate_var0 = !w.whole && q == 0 ? 1e-12 : 1e2});
}

// the current fit's cost on the window [nats, at run_.sigma2]: the whole recording's run, or a
// window's run from it
double ModelSelection::CurrentNats(const Window& w, int iterations) {
  return w.whole ? run_.Nats(run_.sigma2)
                 : RunOn(w, run_.x, path_.jump, iterations, true).Nats(run_.sigma2);
}

// a window's run replaces the fit: the whole run, or on the window's inner half (the states
// there and their linearization), turns of 2 pi beyond it carried on to the end
void ModelSelection::Accept(const Window& w, SmootherRun&& local) {
  if (w.whole) {
    run_ = std::move(local);
    return;
  }
  refit_ = true;
  const size_t span = w.hi - w.lo + 1;
  const size_t a = w.lo == 0 ? 0 : w.lo + span / 4;
  const size_t c = w.hi + 1 == nb_ ? w.hi : w.hi - span / 4;
  auto turns = [&](size_t i) {
    return std::round((local.x[i - w.lo][0] - run_.x[i][0]) / (2 * kPi)) * 2 * kPi;
  };
  const double left = turns(a);
  for (Vec3& x : local.x) x[0] -= left;
  const double right = turns(c);
  AtRun();
  for (size_t i = a; i <= c; ++i) {
    run_.x[i] = local.x[i - w.lo];
    run_.lin[i] = local.lin[i - w.lo];
  }
  for (size_t i = c + 1; i < nb_ && right != 0; ++i) run_.x[i][0] += right;
  // (a shifted state's linearization is no longer its own: formed anew when next needed)
  if (left != 0 || right != 0) run_.lin.clear();
}

// each jump (adjacent jump blocks within a second are one) must pay for itself: without it the
// fit's cost must rise by more than the path search's jump cost (in the fit's inflated
// variance), else it goes (a jump where the data cannot tell two branches apart, say)
void ModelSelection::DropJumpsThatDoNotPay(const std::vector<std::pair<size_t, size_t>>& events) {
  for (const auto& [first, last] : events) {
    std::vector<bool> without = path_.jump;
    for (size_t i = first; i <= last; ++i) without[i] = false;
    const Window w = WindowOf(first, last);
    SmootherRun trial = RunOn(w, run_.x, without, 2, true);
    if (trial.Nats(run_.sigma2) - CurrentNats(w, 2) < p_.path_jump_cost) {
      path_.jump = without;
      Accept(w, std::move(trial));
    }
  }
}

// A kept jump must be a step of the heading. Within one the blocks' line fits poorly (delta
// sweeps tens of degrees in a block), so the path may pass through the cost's other branch
// there; and an event whose net step the rates on either side explain is no jump but an
// excursion that returns: held samples of a dropout, a spike. Each event is fitted again from
// the straight way between its neighbours: an excursion without its jump; a jump whose fit
// departs from the straight way by more than its step (a detour) from the straight way, the
// others where it fits better. A jump within jump_margin_s of an end has too little data on
// that side to be told from an artifact: it is not modelled.
void ModelSelection::TestJumpSteps(const std::vector<std::pair<size_t, size_t>>& events) {
  const double tau = PathTau(p_);
  for (const auto& [first, last] : events) {
    if (!path_.jump[first]) continue;
    std::vector<bool> without = path_.jump;
    for (size_t i = first; i <= last; ++i) without[i] = false;
    const size_t lo = first >= 3 ? first - 3 : 0, hi = std::min(nb_ - 1, last + 3);
    const Window w = WindowOf(first, last);
    const bool at_start = b_.t[first] - b_.t.front() < p_.jump_margin_s;
    if (at_start || b_.t.back() - b_.t[last] < p_.jump_margin_s) {
      // without the jump, from where the fit is and from the inner side's line carried to the
      // end (the end's few blocks may sit on the other branch): the better
      path_.jump = without;
      std::vector<Vec3> x = run_.x;
      const size_t from = at_start ? hi : lo;
      for (size_t i = at_start ? 0 : lo + 1; i < (at_start ? hi : nb_); ++i)
        x[i] = Vec3(x[from][0] + x[from][1] * (b_.t[i] - b_.t[from]), x[from][1], x[from][2]);
      SmootherRun stay = RunOn(w, run_.x, without, -1, true);
      SmootherRun extended = RunOn(w, x, without, -1, false);
      const bool better = extended.Nats(stay.sigma2) < stay.Nats(stay.sigma2);
      Accept(w, better ? std::move(extended) : std::move(stay));
      continue;
    }
    std::vector<Vec3> x = run_.x;
    const double step = WrapPi(x[hi][0] - x[lo][0]);
    const double shift = x[lo][0] + step - x[hi][0];  // a whole turn where the path went round
    const double rate = step / (b_.t[hi] - b_.t[lo]);
    double excursion = 0;
    for (size_t i = lo + 1; i < nb_; ++i) {
      if (i < hi) {
        x[i][0] = x[lo][0] + rate * (b_.t[i] - b_.t[lo]);
        x[i][1] = rate;
        excursion = std::max(excursion, std::abs(run_.x[i][0] - x[i][0]));
      } else {
        x[i][0] += shift;
      }
    }
    // the step beyond what the rates on either side carry; below the path search's smallest
    // jump it is no jump
    const double carried = 0.5 * (run_.x[lo][1] + run_.x[hi][1]) * (b_.t[hi] - b_.t[lo]);
    if (std::abs(step - carried) < 2 * tau) {
      path_.jump = without;
      Accept(w, RunOn(w, x, without, -1, false));
      continue;
    }
    SmootherRun straight = RunOn(w, x, path_.jump, -1, false);
    if (excursion > std::abs(step) || straight.Nats(run_.sigma2) < CurrentNats(w, -1))
      Accept(w, std::move(straight));
  }
}

// Each jump event is tested on a window: the blocks within jump_test_window_s of it, or the
// whole recording where that would be a quarter of it or more (a window's test costs two runs on
// it, the whole recording's one). With q > 0 the estimate near an event hardly depends on data
// further away (with the grid's smallest q the rate wanders by 2.6 deg/s in 20 s: the smoother's
// memory is a few seconds), so on a long recording with many jumps (a fusion filter restarting
// after each gap) each test costs its window, not the whole recording. A window's runs start from
// a diffuse state at its first block, with and without the change alike, and are compared on the
// window; with q = 0 (a line between the jumps, whose rate is one for the whole recording and
// which a window would free) the rate is held at the whole recording's there. An accepted change
// replaces the estimate on the window's inner half, and the whole recording is fitted once more
// after the tests.
void ModelSelection::TestJumps() {
  const Model& m = models_[chosen_];
  if (!m.jumps) return;
  const std::vector<std::pair<size_t, size_t>> events = JumpEvents(b_, path_.jump);
  DropJumpsThatDoNotPay(events);
  TestJumpSteps(events);
  if (refit_) run_ = RunSmoother(problem_, b_, run_.x, {.q = m.q, .jumps = &path_.jump});
}

HeadingSmootherResult ModelSelection::Result() const {
  const Model& m = models_[chosen_];
  HeadingSmootherResult out;
  for (const Model& tried : models_) out.tried.push_back({tried.q, tried.jumps, tried.cv});
  for (size_t i = 0; i < nb_ && have_jumps_; ++i)
    if (candidates_[i]) out.candidate_jump_t_rel_s.push_back(b_.t[i]);
  out.delta_rad = PerSample(d_, b_, run_.x);
  double cost = run_.cost;
  if (m.jumps)
    cost += StepThroughJumps(d_, f_, b_, run_.x, path_.jump, 2 * PathTau(p_), &out.delta_rad);
  out.q_rad2_s3 = m.q;
  if (m.jumps)
    for (size_t i = 0; i < nb_; ++i)
      if (path_.jump[i]) out.jump_t_rel_s.push_back(b_.t[i]);
  out.sigma_rad_s = std::sqrt(run_.sigma2);
  out.cv_cost = m.cv;
  out.effective_parameters = run_.effective_parameters;
  out.cost = cost;
  return out;
}

}  // namespace

HeadingSmootherResult SmoothHeading(const ConstraintData& d,
                                    const FixedAxesResidual& f,
                                    const HeadingSmootherParams& p,
                                    const std::vector<double>& start_delta,
                                    const std::vector<double>& start_jumps) {
  p.Validate();
  if (d.size() < 2) {
    HeadingSmootherResult out;
    out.delta_rad.assign(d.size(), start_delta.empty() ? 0.0 : start_delta.front());
    return out;
  }
  ModelSelection selection(d, f, p);
  selection.SearchPath(start_delta, start_jumps);
  selection.ChooseModel();
  selection.TestJumps();
  return selection.Result();
}

double ProfileCost(const ConstraintData& d,
                   const FixedAxesResidual& f,
                   const HeadingSmootherParams& p) {
  p.Validate();
  if (d.size() < 2) return 0;
  const Blocks b = MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p));
  const StateGrid grid(p.grid_states);
  double cost = 0;
  std::vector<double> costs(p.grid_states);
  for (size_t i = 0; i < b.size(); ++i) {
    grid.Costs(b.m[i], costs.data());
    cost += std::max(0.0, *std::min_element(costs.begin(), costs.end()));
  }
  return cost;
}

}  // namespace elbowcal
