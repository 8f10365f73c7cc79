#include "sim/motion.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "common/recording.h"
#include "common/rotation.h"

namespace elbowcal {
namespace {

constexpr double kTwoPi = 2.0 * kPi;

// sum of sinusoids with analytic derivatives: x(t) = sum_i a_i sin(w_i t + p_i)
struct SineSum {
  struct Term {
    double a, w, p;
  };
  std::vector<Term> terms;

  // n terms with frequencies uniform in [f_lo, f_hi] Hz and unit RMS in total
  static SineSum Random(int n, double f_lo, double f_hi, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> freq(f_lo, f_hi), phase(0.0, kTwoPi);
    SineSum s;
    const double a = std::sqrt(2.0 / n);
    for (int i = 0; i < n; ++i) s.terms.push_back({a, kTwoPi * freq(rng), phase(rng)});
    return s;
  }
  void Eval(double t, double scale, double& x, double& xd, double& xdd) const {
    x = xd = xdd = 0;
    for (const Term& k : terms) {
      const double s = std::sin(k.w * t + k.p), c = std::cos(k.w * t + k.p);
      x += scale * k.a * s;
      xd += scale * k.a * k.w * c;
      xdd -= scale * k.a * k.w * k.w * s;
    }
  }
};

using Pose = std::array<double, kNumJoints>;  // [deg]

Pose ClampToRange(Pose p) {
  p[kFe] = std::clamp(p[kFe], kFeMinDeg + 5, kFeMaxDeg - 5);
  p[kPs] = std::clamp(p[kPs], kPsMinDeg + 5, kPsMaxDeg - 5);
  return p;
}

// Task motion: minimum-jerk (quintic) moves between keyframes with holds, plus a small smooth
// physiological variation on every joint so that no sample is perfectly still.
class KeyframeMotion : public Motion {
 public:
  struct Segment {
    double t0, T;
    Pose from, to;  // [deg]
  };
  KeyframeMotion(std::vector<Segment> segments,
                 double duration,
                 std::array<SineSum, 5> wobble,
                 double wobble_deg)
      : segments_(std::move(segments)),
        duration_(duration),
        wobble_(std::move(wobble)),
        wobble_deg_(wobble_deg) {}

  JointState Evaluate(double t) const override {
    auto it = std::upper_bound(
        segments_.begin(), segments_.end(), t, [](double t, const Segment& s) { return t < s.t0; });
    const Segment& s = *(it == segments_.begin() ? it : std::prev(it));
    const double tau = std::clamp((t - s.t0) / s.T, 0.0, 1.0);
    // minimum-jerk profile: s = 10 tau^3 - 15 tau^4 + 6 tau^5
    const double p = tau * tau * tau * (10 - 15 * tau + 6 * tau * tau);
    const double pd = 30 * tau * tau * (1 - tau) * (1 - tau) / s.T;
    const double pdd = 60 * tau * (1 - tau) * (1 - 2 * tau) / (s.T * s.T);
    JointState js;
    for (int j = 0; j < kNumJoints; ++j) {
      const double d = (s.to[j] - s.from[j]) * kDegToRad;
      double w, wd, wdd;
      wobble_[j].Eval(t, wobble_deg_ * kDegToRad, w, wd, wdd);
      js.q[j] = s.from[j] * kDegToRad + d * p + w;
      js.qd[j] = d * pd + wd;
      js.qdd[j] = d * pdd + wdd;
    }
    return js;
  }
  double duration_s() const override { return duration_; }

 private:
  std::vector<Segment> segments_;
  double duration_;
  std::array<SineSum, 5> wobble_;
  double wobble_deg_;
};

struct Keyframe {
  Pose pose;
  double move;  // relative duration of the move into this keyframe
  double hold;  // relative duration of the hold at it
};

// one cycle of each task, from rest back to rest (rest is the first keyframe, not repeated)
const std::vector<Keyframe>& TaskCycle(MotionKind kind) {
  // poses: shoulder flexion, abduction, rotation, fe, ps [deg]
  static const std::vector<Keyframe> pick_and_place = {
      {{40, 15, 10, 25, -60}, 1.0, 0.25},   // reach to the object, pronated grasp
      {{45, 10, 5, 70, -40}, 0.7, 0.0},     // lift
      {{35, 35, -25, 45, -70}, 1.0, 0.0},   // transport sideways
      {{30, 30, -20, 30, -55}, 0.7, 0.25},  // place
      {{10, 10, 0, 80, 0}, 1.0, 0.3},       // back to rest
  };
  static const std::vector<Keyframe> drinking = {
      {{35, 10, 5, 30, 10}, 1.0, 0.2},    // reach for the cup
      {{30, 25, 25, 135, 40}, 1.2, 0.0},  // bring it to the mouth
      {{35, 30, 25, 130, 70}, 0.6, 0.5},  // tilt and drink (supination)
      {{30, 25, 25, 135, 40}, 0.6, 0.0},  // tilt back
      {{35, 10, 5, 30, 10}, 1.2, 0.2},    // put the cup down
      {{10, 10, 0, 80, 0}, 1.0, 0.3},     // back to rest
  };
  return kind == MotionKind::kDrinking ? drinking : pick_and_place;
}

std::unique_ptr<Motion> MakeTaskMotion(const Scenario& sc, std::mt19937_64& rng) {
  const double duration = sc.ResolvedDuration();
  const double nominal_cycle_s = sc.motion.speed == MotionSpeed::kSlow   ? 8.5
                                 : sc.motion.speed == MotionSpeed::kFast ? 3.5
                                                                         : 6.0;
  const int cycles = std::max(1, static_cast<int>(std::lround(duration / nominal_cycle_s)));
  const std::vector<Keyframe>& cycle = TaskCycle(sc.motion.kind);
  double units = 0;
  for (const Keyframe& k : cycle) units += k.move + k.hold;
  const double scale = duration / (cycles * units);

  std::normal_distribution<double> vary(0.0, 1.0);
  auto perturb = [&](Pose p) {
    for (double& x : p) x += sc.motion.variability_deg * vary(rng);
    return ClampToRange(p);
  };
  std::vector<KeyframeMotion::Segment> segs;
  Pose at = perturb(cycle.back().pose);
  double t = 0;
  for (int c = 0; c < cycles; ++c) {
    for (const Keyframe& k : cycle) {
      const Pose next = perturb(k.pose);
      segs.push_back({t, k.move * scale, at, next});
      t += k.move * scale;
      if (k.hold > 0) {
        segs.push_back({t, k.hold * scale, next, next});
        t += k.hold * scale;
      }
      at = next;
    }
  }
  std::array<SineSum, 5> wobble;
  for (SineSum& w : wobble) w = SineSum::Random(3, 0.2, 1.2, rng);
  return std::make_unique<KeyframeMotion>(std::move(segs), duration, std::move(wobble), 2.0);
}

// Band-limited random motion of the active joints, squashed smoothly into the anatomical range:
// q = c + h tanh(x(t)), x a unit-RMS sum of sinusoids.
class RandomMotion : public Motion {
 public:
  RandomMotion(
      double duration, Pose center, Pose half, std::array<bool, 5> active, std::array<SineSum, 5> x)
      : duration_(duration), center_(center), half_(half), active_(active), x_(std::move(x)) {}

  JointState Evaluate(double t) const override {
    JointState js;
    for (int j = 0; j < kNumJoints; ++j) {
      js.q[j] = center_[j] * kDegToRad;
      if (!active_[j]) continue;
      double u, ud, udd;
      x_[j].Eval(t, 1.0, u, ud, udd);
      const double y = std::tanh(u), yd = (1 - y * y) * ud;
      const double ydd = -2 * y * yd * ud + (1 - y * y) * udd;
      const double h = half_[j] * kDegToRad;
      js.q[j] += h * y;
      js.qd[j] = h * yd;
      js.qdd[j] = h * ydd;
    }
    return js;
  }
  double duration_s() const override { return duration_; }

 private:
  double duration_;
  Pose center_, half_;
  std::array<bool, 5> active_;
  std::array<SineSum, 5> x_;
};

std::unique_ptr<Motion> MakeRandomMotion(const Scenario& sc, std::mt19937_64& rng) {
  const Pose center = {30, 25, 0, 75, 0};
  const double a = sc.motion.amplitude_deg;
  const Pose half = {std::min(a, 35.0),
                     std::min(a, 25.0),
                     std::min(a, 40.0),
                     std::min(a, 70.0),
                     std::min(a, 75.0)};
  std::array<bool, 5> active = {true, true, true, true, true};
  const MotionKind k = sc.motion.kind;
  if (k == MotionKind::kFeOnly) active = {false, false, false, true, false};
  if (k == MotionKind::kPsOnly) active = {false, false, false, false, true};
  if (k == MotionKind::kShoulderOnly) active = {true, true, true, false, false};
  if (k == MotionKind::kFeShoulder) active = {true, true, true, true, false};
  std::array<SineSum, 5> x;
  const double f_lo = std::min(0.05, 0.5 * sc.motion.bandwidth_hz);
  for (SineSum& s : x) s = SineSum::Random(6, f_lo, sc.motion.bandwidth_hz, rng);
  return std::make_unique<RandomMotion>(sc.ResolvedDuration(), center, half, active, std::move(x));
}

// Natural cubic spline through (t_i, y_i) with analytic first and second derivatives.
class CubicSpline {
 public:
  CubicSpline(std::vector<double> t, std::vector<double> y) : t_(std::move(t)), y_(std::move(y)) {
    const size_t n = t_.size();
    m_.assign(n, 0.0);  // second derivatives at the knots; natural ends m = 0
    if (n < 3) return;
    std::vector<double> c(n, 0.0), d(n, 0.0);
    for (size_t i = 1; i + 1 < n; ++i) {  // Thomas algorithm on the tridiagonal system
      const double h0 = t_[i] - t_[i - 1], h1 = t_[i + 1] - t_[i];
      const double rhs = 6 * ((y_[i + 1] - y_[i]) / h1 - (y_[i] - y_[i - 1]) / h0);
      const double diag = 2 * (h0 + h1) - h0 * c[i - 1];
      c[i] = h1 / diag;
      d[i] = (rhs - h0 * d[i - 1]) / diag;
    }
    for (size_t i = n - 2; i >= 1; --i) m_[i] = d[i] - c[i] * m_[i + 1];
  }
  void Eval(double t, double& y, double& yd, double& ydd) const {
    t = std::clamp(t, t_.front(), t_.back());
    size_t i = std::upper_bound(t_.begin(), t_.end(), t) - t_.begin();
    i = std::clamp<size_t>(i, 1, t_.size() - 1) - 1;
    const double h = t_[i + 1] - t_[i], a = (t_[i + 1] - t) / h, b = (t - t_[i]) / h;
    y = a * y_[i] + b * y_[i + 1] +
        ((a * a * a - a) * m_[i] + (b * b * b - b) * m_[i + 1]) * h * h / 6;
    yd = (y_[i + 1] - y_[i]) / h + ((1 - 3 * a * a) * m_[i] + (3 * b * b - 1) * m_[i + 1]) * h / 6;
    ydd = a * m_[i] + b * m_[i + 1];
  }

 private:
  std::vector<double> t_, y_, m_;
};

class ReplayMotion : public Motion {
 public:
  ReplayMotion(std::vector<CubicSpline> s, double t0, double duration)
      : s_(std::move(s)), t0_(t0), duration_(duration) {}
  JointState Evaluate(double t) const override {
    JointState js;
    for (int j = 0; j < kNumJoints; ++j) {
      s_[j].Eval(t0_ + t, js.q[j], js.qd[j], js.qdd[j]);
      js.q[j] *= kDegToRad;
      js.qd[j] *= kDegToRad;
      js.qdd[j] *= kDegToRad;
    }
    return js;
  }
  double duration_s() const override { return duration_; }

 private:
  std::vector<CubicSpline> s_;
  double t0_, duration_;
};

std::unique_ptr<Motion> MakeReplayMotion(const Scenario& sc) {
  static const char* kColumns[] = {"t",
                                   "shoulder_flexion_deg",
                                   "shoulder_abduction_deg",
                                   "shoulder_rotation_deg",
                                   "fe_deg",
                                   "ps_deg"};
  const std::string& path = sc.motion.file;
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open joint-angle file");
  std::string line;
  int line_no = 0;
  std::vector<int> col(6, -1);
  std::vector<std::vector<double>> data(6);
  bool have_header = false;
  size_t n_fields = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos ||
        line[line.find_first_not_of(" \t")] == '#')
      continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) {
      x.erase(0, x.find_first_not_of(" \t"));
      x.erase(x.find_last_not_of(" \t") + 1);
      f.push_back(x);
    }
    if (!have_header) {
      for (int c = 0; c < 6; ++c) {
        auto it = std::find(f.begin(), f.end(), kColumns[c]);
        if (it == f.end())
          throw InputError(path, line_no, kColumns[c], "required column is missing");
        col[c] = static_cast<int>(it - f.begin());
      }
      n_fields = f.size();
      have_header = true;
      continue;
    }
    if (f.size() != n_fields)
      throw InputError(path, line_no, "", "expected " + std::to_string(n_fields) + " fields");
    for (int c = 0; c < 6; ++c) {
      char* end = nullptr;
      const std::string& s = f[col[c]];
      const double v = std::strtod(s.c_str(), &end);
      if (s.empty() || *end != '\0' || !std::isfinite(v))
        throw InputError(path, line_no, kColumns[c], "not a finite number: '" + s + "'");
      if (c == 0 && !data[0].empty() && v <= data[0].back())
        throw InputError(path, line_no, "t", "time must increase strictly");
      if (c == 4 && (v < kFeMinDeg || v > kFeMaxDeg))
        throw InputError(path, line_no, "fe_deg", "outside the anatomical range [0, 150] deg");
      if (c == 5 && (v < kPsMinDeg || v > kPsMaxDeg))
        throw InputError(path, line_no, "ps_deg", "outside the anatomical range [-80, 80] deg");
      data[c].push_back(v);
    }
  }
  if (data[0].size() < 4) throw InputError(path, line_no, "", "too few rows (at least 4 needed)");
  std::vector<CubicSpline> splines;
  for (int c = 1; c < 6; ++c) splines.emplace_back(data[0], data[c]);
  const double span = data[0].back() - data[0].front();
  double duration = sc.motion.duration_s > 0 ? sc.motion.duration_s : span;
  if (duration > span + 1e-9)
    throw ConfigError(path,
                      "motion.duration_s",
                      "longer than the replay file's span of " + std::to_string(span) + " s");
  return std::make_unique<ReplayMotion>(std::move(splines), data[0].front(), duration);
}

}  // namespace

std::unique_ptr<Motion> MakeMotion(const Scenario& sc, std::mt19937_64& rng) {
  const MotionKind k = sc.motion.kind;
  if (k == MotionKind::kPickAndPlace || k == MotionKind::kDrinking) return MakeTaskMotion(sc, rng);
  if (k == MotionKind::kReplay) return MakeReplayMotion(sc);
  return MakeRandomMotion(sc, rng);
}

}  // namespace elbowcal
