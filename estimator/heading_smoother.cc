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

HeadingSmootherResult SmoothHeading(const ConstraintData& d,
                                    const FixedAxesResidual& f,
                                    const HeadingSmootherParams& p,
                                    const std::vector<double>& start_delta,
                                    const std::vector<double>& start_jumps) {
  p.Validate();
  HeadingSmootherResult out;
  const size_t n = d.size();
  if (n < 2) {
    out.delta_rad.assign(n, start_delta.empty() ? 0.0 : start_delta.front());
    return out;
  }
  const Blocks b = MakeBlocks(d, &f, p.block_s, MaxEmptyBlocks(p));
  const size_t nb = b.size();
  // the residuals of smooth motion are correlated from sample to sample (inclination errors,
  // soft tissue): from the first path's residuals, the variance inflation (1 + rho) / (1 - rho)
  // that makes n correlated residuals count as the n (1 - rho) / (1 + rho) independent ones they
  // are worth; the path is then searched again with the inflated variance
  auto residual_stats = [&](const std::vector<double>& delta_per_block, double* mean_e2) {
    double ee = 0, lag = 0, prev = 0;
    for (size_t i = 0; i < nb; ++i) {
      const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        double e, de;
        EvaluateCS(f, k, c, sn, &e, &de);
        ee += e * e;
        if (k > 0) lag += e * prev;
        prev = e;
      }
    }
    *mean_e2 = ee / n;
    return std::clamp(ee > 0 ? lag / ee : 0.0, 0.0, 0.99);
  };
  // linearization points from a path (rates by central differences) and a carrying angle
  auto states_from = [&](const std::vector<double>& delta_per_block, double sin_beta) {
    std::vector<Vec3> x(nb);
    for (size_t i = 0; i < nb; ++i) {
      const size_t lo = i > 0 ? i - 1 : i, hi = i + 1 < nb ? i + 1 : i;
      const double rate =
          hi > lo ? (delta_per_block[hi] - delta_per_block[lo]) / (b.t[hi] - b.t[lo]) : 0.0;
      x[i] = Vec3(delta_per_block[i], rate, sin_beta);
    }
    return x;
  };
  // the start per block, with its own jumps: steps beyond the path search's smooth range
  const bool have_start = start_delta.size() == n;
  Path start;
  if (have_start) {
    const double tau = PathTau(p);
    start.delta.resize(nb);
    start.jump.assign(nb, false);
    for (size_t i = 0; i < nb; ++i) start.delta[i] = start_delta[std::min(b.begin[i], n - 1)];
    if (start_jumps.empty()) {
      for (size_t i = 1; i < nb; ++i)
        start.jump[i] = std::abs(start.delta[i] - start.delta[i - 1]) > 3 * tau;
    }
    MarkJumpBlocks(b, start_jumps, &start.jump);
  }

  // the carrying angle of a path: the median of u . Rz(delta) v2 over its samples
  auto sin_beta_of = [&](const std::vector<double>& delta_per_block) {
    std::vector<double> v(n);
    for (size_t i = 0; i < nb; ++i) {
      const double c = std::cos(delta_per_block[i]), sn = std::sin(delta_per_block[i]);
      for (size_t k = b.begin[i]; k < b.begin[i + 1]; ++k) {
        double e, de, h, dh;
        EvaluateCS(f, k, c, sn, &e, &de, &h, &dh);
        v[k] = h;
      }
    }
    return Median(std::move(v));
  };
  CarryingPrior carrying;
  if (p.carrying_std_deg > 0) carrying.var = std::pow(p.carrying_std_deg * kDegToRad, 2);

  Path path;
  double inflation = 1.0;
  if (have_start && !p.search_path) {
    double mean_e2;
    const double rho = residual_stats(start.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    path = start;
    path.sigma2 = mean_e2 * inflation;
    carrying.sin_beta = sin_beta_of(path.delta);
  } else {
    path = ViterbiPath(b, p, 0.0, {}, true);
    double mean_e2;
    const double rho = residual_stats(path.delta, &mean_e2);
    inflation = (1 + rho) / (1 - rho);
    const double sigma2 = path.sigma2 * inflation;
    // the path from the constraint alone, whose carrying angle (its median: a wrong branch or a
    // false jump over a minority of the samples does not move it) then enters the search
    path = ViterbiPath(b, p, sigma2, {});
    // the residual correlation again, now from a continuous path (the blocks' own minima jump
    // between branches where the data are ambiguous, which correlates their residuals)
    const double floor = path.sigma2 / inflation;
    const double rho_path = residual_stats(path.delta, &mean_e2);
    inflation = (1 + rho_path) / (1 - rho_path);
    const double sigma2_path = floor * inflation;
    path.sigma2 = sigma2_path;
    if (carrying.on()) {
      carrying.sin_beta = sin_beta_of(path.delta);
      path = ViterbiPath(b, p, sigma2_path, carrying);
    }
    if (have_start) {
      // the given start, where it fits better than the path
      double cost_start = 0, cost_path = 0;
      for (size_t i = 0; i < nb; ++i) {
        cost_start += BlockCost(b.m[i], std::cos(start.delta[i]), std::sin(start.delta[i]));
        cost_path += BlockCost(b.m[i], std::cos(path.delta[i]), std::sin(path.delta[i]));
      }
      if (cost_start <= cost_path) {
        const double sigma2 = path.sigma2;
        path = start;
        path.sigma2 = sigma2;
      }
    }
  }
  MarkGapJumps(d, b, p.jump_margin_s, &path.jump);
  // (the carrying angle's first value: the path's; the smoother then estimates it with delta)
  if (carrying.on()) carrying.sin_beta = sin_beta_of(path.delta);
  const std::vector<Vec3> x0 = states_from(path.delta, carrying.sin_beta);
  const bool have_jumps =
      p.allow_jumps && std::find(path.jump.begin(), path.jump.end(), true) != path.jump.end();

  const std::vector<bool> candidates = path.jump;
  std::vector<double> qs;
  if (p.fixed_q >= 0) {
    qs = {p.fixed_q};
  } else {
    for (double q : p.q_grid)
      if (q == 0 || p.allow_wander) qs.push_back(q);
    std::sort(qs.begin(), qs.end());
  }
  // each (q, jumps), from the simplest up, scored by two-fold cross-validation over segments of
  // cv_segment_s: the residuals of the held-out half at the delta(t) the other half predicts
  // there. Residuals correlated over less than a segment (inclination errors, soft tissue) cannot
  // be fitted by a wiggling delta(t) there, so the score does not reward fitting them, which a
  // likelihood of white residuals would.
  std::vector<char> fold[2] = {std::vector<char>(nb), std::vector<char>(nb)};
  for (size_t i = 0; i < nb; ++i) {
    const long seg = static_cast<long>(std::floor((b.t[i] - b.t[0]) / p.cv_segment_s));
    fold[0][i] = seg % 2 == 0;
    fold[1][i] = seg % 2 == 1;
  }
  struct Model {
    double q;
    bool jumps;
    double cv;
    SmootherRun run;  // the fit on all blocks, which the folds start from
  };
  std::vector<Model> models;
  // every model's fit starts from x0, linearized once
  std::vector<Linearized> lin0(nb);
  Linearize(d, f, b, x0, carrying, nullptr, false, &lin0);
  double q_best_plain = 0;  // the best q without jumps
  // (scored only where there is a choice; jumps_only: the group with the jumps alone, every q)
  const bool compare = qs.size() > 1 || (have_jumps && !p.jumps_only);
  if (have_jumps && p.jumps_only) q_best_plain = qs.back();
  for (int with_jumps = have_jumps && p.jumps_only ? 1 : 0; with_jumps <= (have_jumps ? 1 : 0);
       ++with_jumps) {
    // the score over q has one minimum: once two q in a row past the group's best score
    // more than cv_stop above it, q further on are not tried. Without the jumps q rises from 0;
    // with them it falls from the best q without them, as q beyond it are not tried: without the
    // jumps the rate must also follow the steps, so the q they need is no larger (and a large q
    // with jumps fits the noise)
    std::vector<double> group_qs = qs;
    if (with_jumps) {
      std::erase_if(group_qs, [&](double q) { return q > q_best_plain; });
      std::reverse(group_qs.begin(), group_qs.end());
    }
    const size_t group_begin = models.size();
    double group_best = std::numeric_limits<double>::infinity();
    int worse = 0;
    for (double q : group_qs) {
      if (worse >= 2) break;
      const std::vector<bool>* jumps = with_jumps ? &path.jump : nullptr;
      Model m{q,
              with_jumps == 1,
              0.0,
              RunSmoother(
                  d, f, b, x0, q, jumps, path.sigma2, inflation, carrying, p, nullptr, -1, &lin0)};
      if (compare) {
        // (from the fit's own last linearization, which is at its estimate)
        for (const std::vector<char>& held : fold)
          m.cv += RunSmoother(d,
                              f,
                              b,
                              m.run.x,
                              q,
                              jumps,
                              path.sigma2,
                              inflation,
                              carrying,
                              p,
                              &held,
                              2,
                              &m.run.lin)
                      .held_out_cost;
      }
      m.run.lin = {};  // not needed further (a model's fit is kept for the choice)
      if (m.cv < group_best) {
        group_best = m.cv;
        if (!with_jumps) q_best_plain = q;
        worse = 0;
      } else if (m.cv > group_best * (1 + p.cv_stop)) {
        ++worse;
      }
      models.push_back(std::move(m));
    }
    // (the models from the simplest up, q rising within each group)
    if (with_jumps) std::reverse(models.begin() + group_begin, models.end());
  }
  // the best score; then the simplest model within cv_tolerance of it
  double best_cv = std::numeric_limits<double>::infinity();
  for (const Model& m : models) best_cv = std::min(best_cv, m.cv);
  size_t chosen = 0;
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].cv <= best_cv * (1 + p.cv_tolerance)) {
      chosen = i;
      break;
    }
  }
  for (const Model& m : models) out.tried.push_back({m.q, m.jumps, m.cv});
  const Model& m = models[chosen];
  SmootherRun run = m.run;
  // the blocks linearized at run.x, where the tests below start (a model's were not kept; a
  // run that replaces it brings its own)
  auto at_run = [&]() -> const std::vector<Linearized>* {
    if (run.lin.empty()) {
      run.lin.resize(nb);
      Linearize(d, f, b, run.x, carrying, nullptr, false, &run.lin);
    }
    return &run.lin;
  };
  // Each jump event is tested on a window: the blocks within jump_test_window_s of it, or the
  // whole recording where that would be a quarter of it or more (a window's test costs two runs
  // on it, the whole recording's one). With q > 0 the estimate near an event hardly depends on
  // data further away (with the grid's smallest q the rate wanders by 2.6 deg/s in 20 s: the
  // smoother's memory is a few seconds), so on a long recording with many jumps (a fusion filter
  // restarting after each gap) each test costs its window, not the whole recording. A window's runs
  // start from a diffuse state at its first block, with and without the change alike, and are
  // compared on the window; with q = 0 (a line between the jumps, whose rate is one for the whole
  // recording and which a window would free) the rate is held at the whole recording's there. An
  // accepted change replaces the estimate on the window's inner half, and the whole recording is
  // fitted once more after the tests.
  struct Window {
    size_t lo = 0, hi = 0;  // blocks, inclusive
    bool whole = true;
    Blocks blocks;  // lo to hi (empty where whole)
  };
  auto window_of = [&](size_t first, size_t last) {
    Window w;
    const double reach = p.jump_test_window_s;
    w.lo = std::lower_bound(b.t.begin(), b.t.end(), b.t[first] - reach) - b.t.begin();
    w.hi = std::upper_bound(b.t.begin(), b.t.end(), b.t[last] + reach) - b.t.begin() - 1;
    w.whole = 4 * (w.hi - w.lo + 1) >= nb;
    if (w.whole) {
      w.lo = 0;
      w.hi = nb - 1;
    } else {
      w.blocks = SubBlocks(b, w.lo, w.hi);
    }
    return w;
  };
  // a run on the window from x (the whole recording's states) with the jumps; from_run: x is
  // run.x, whose linearization is at hand
  auto run_on = [&](const Window& w,
                    const std::vector<Vec3>& x,
                    const std::vector<bool>& jumps,
                    int iterations,
                    bool from_run) {
    // (a window's slices of them)
    std::vector<Vec3> window_x;
    std::vector<bool> window_jumps;
    std::vector<Linearized> window_lin;
    if (!w.whole) {
      const auto lo = static_cast<std::ptrdiff_t>(w.lo),
                 end = static_cast<std::ptrdiff_t>(w.hi + 1);
      window_x.assign(x.begin() + lo, x.begin() + end);
      window_jumps.assign(jumps.begin() + lo, jumps.begin() + end);
      if (from_run) window_lin.assign(at_run()->begin() + lo, at_run()->begin() + end);
    }
    const std::vector<Linearized>* lin = !from_run ? nullptr : w.whole ? at_run() : &window_lin;
    return RunSmoother(d,
                       f,
                       w.whole ? b : w.blocks,
                       w.whole ? x : window_x,
                       m.q,
                       w.whole ? &jumps : &window_jumps,
                       path.sigma2,
                       inflation,
                       carrying,
                       p,
                       nullptr,
                       iterations,
                       lin,
                       !w.whole && m.q == 0 ? 1e-12 : 1e2);
  };
  // the current fit's cost on the window [nats, at run.sigma2]: the whole recording's run, or a
  // window's run from it
  auto current_nats = [&](const Window& w, int iterations) {
    return w.whole ? run.Nats(run.sigma2)
                   : run_on(w, run.x, path.jump, iterations, true).Nats(run.sigma2);
  };
  bool refit = false;  // a window's change was accepted: the whole recording is fitted again
  // a window's run replaces the fit: the whole run, or on the window's inner half (the states
  // there and their linearization), turns of 2 pi beyond it carried on to the end
  auto accept = [&](const Window& w, SmootherRun&& local) {
    if (w.whole) {
      run = std::move(local);
      return;
    }
    refit = true;
    const size_t span = w.hi - w.lo + 1;
    const size_t a = w.lo == 0 ? 0 : w.lo + span / 4;
    const size_t c = w.hi + 1 == nb ? w.hi : w.hi - span / 4;
    auto turns = [&](size_t i) {
      return std::round((local.x[i - w.lo][0] - run.x[i][0]) / (2 * kPi)) * 2 * kPi;
    };
    const double left = turns(a);
    for (Vec3& x : local.x) x[0] -= left;
    const double right = turns(c);
    at_run();
    for (size_t i = a; i <= c; ++i) {
      run.x[i] = local.x[i - w.lo];
      run.lin[i] = local.lin[i - w.lo];
    }
    for (size_t i = c + 1; i < nb && right != 0; ++i) run.x[i][0] += right;
    // (a shifted state's linearization is no longer its own: formed anew when next needed)
    if (left != 0 || right != 0) run.lin.clear();
  };
  if (m.jumps) {
    // each jump (adjacent jump blocks within a second are one) must pay for itself: without
    // it the fit's cost must rise by more than the path search's jump cost (in the fit's inflated
    // variance), else it goes (a jump where the data cannot tell two branches apart, say)
    const std::vector<std::pair<size_t, size_t>> events = JumpEvents(b, path.jump);
    for (const auto& [first, last] : events) {
      std::vector<bool> without = path.jump;
      for (size_t i = first; i <= last; ++i) without[i] = false;
      const Window w = window_of(first, last);
      SmootherRun trial = run_on(w, run.x, without, 2, true);
      if (trial.Nats(run.sigma2) - current_nats(w, 2) < p.path_jump_cost) {
        path.jump = without;
        accept(w, std::move(trial));
      }
    }
    // a kept jump must be a step of the heading. Within one the blocks' line fits poorly (delta
    // sweeps tens of degrees in a block), so the path may pass through the cost's other branch
    // there; and an event whose net step the rates on either side explain is no jump but an
    // excursion that returns: held samples of a dropout, a spike. Each event is fitted again from
    // the straight way between its neighbours: an excursion without its jump; a jump whose fit
    // departs from the straight way by more than its step (a detour) from the straight way,
    // the others where it fits better. A jump within jump_margin_s of an end has too little data
    // on that side to be told from an artifact: it is not modelled.
    const double tau = PathTau(p);
    for (const auto& [first, last] : events) {
      if (!path.jump[first]) continue;
      std::vector<bool> without = path.jump;
      for (size_t i = first; i <= last; ++i) without[i] = false;
      const size_t lo = first >= 3 ? first - 3 : 0, hi = std::min(nb - 1, last + 3);
      const Window w = window_of(first, last);
      const bool at_start = b.t[first] - b.t.front() < p.jump_margin_s;
      if (at_start || b.t.back() - b.t[last] < p.jump_margin_s) {
        // without the jump, from where the fit is and from the inner side's line carried to the
        // end (the end's few blocks may sit on the other branch): the better
        path.jump = without;
        std::vector<Vec3> x = run.x;
        const size_t from = at_start ? hi : lo;
        for (size_t i = at_start ? 0 : lo + 1; i < (at_start ? hi : nb); ++i)
          x[i] = Vec3(x[from][0] + x[from][1] * (b.t[i] - b.t[from]), x[from][1], x[from][2]);
        SmootherRun stay = run_on(w, run.x, without, -1, true);
        SmootherRun extended = run_on(w, x, without, -1, false);
        const bool better = extended.Nats(stay.sigma2) < stay.Nats(stay.sigma2);
        accept(w, better ? std::move(extended) : std::move(stay));
        continue;
      }
      std::vector<Vec3> x = run.x;
      const double step = WrapPi(x[hi][0] - x[lo][0]);
      const double shift = x[lo][0] + step - x[hi][0];  // a whole turn where the path went round
      const double rate = step / (b.t[hi] - b.t[lo]);
      double excursion = 0;
      for (size_t i = lo + 1; i < nb; ++i) {
        if (i < hi) {
          x[i][0] = x[lo][0] + rate * (b.t[i] - b.t[lo]);
          x[i][1] = rate;
          excursion = std::max(excursion, std::abs(run.x[i][0] - x[i][0]));
        } else {
          x[i][0] += shift;
        }
      }
      // the step beyond what the rates on either side carry; below the path search's smallest
      // jump it is no jump
      const double carried = 0.5 * (run.x[lo][1] + run.x[hi][1]) * (b.t[hi] - b.t[lo]);
      if (std::abs(step - carried) < 2 * tau) {
        path.jump = without;
        accept(w, run_on(w, x, without, -1, false));
        continue;
      }
      SmootherRun straight = run_on(w, x, path.jump, -1, false);
      if (excursion > std::abs(step) || straight.Nats(run.sigma2) < current_nats(w, -1))
        accept(w, std::move(straight));
    }
    if (refit)
      run = RunSmoother(d, f, b, run.x, m.q, &path.jump, path.sigma2, inflation, carrying, p);
  }
  for (size_t i = 0; i < nb && have_jumps; ++i)
    if (candidates[i]) out.candidate_jump_t_rel_s.push_back(b.t[i]);
  out.delta_rad = PerSample(d, b, run.x);
  if (m.jumps)
    run.cost += StepThroughJumps(d, f, b, run.x, path.jump, 2 * PathTau(p), &out.delta_rad);
  out.q_rad2_s3 = m.q;
  if (m.jumps)
    for (size_t i = 0; i < nb; ++i)
      if (path.jump[i]) out.jump_t_rel_s.push_back(b.t[i]);
  out.sigma_rad_s = std::sqrt(run.sigma2);
  out.cv_cost = m.cv;
  out.effective_parameters = run.effective_parameters;
  out.cost = run.cost;
  return out;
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
