#include "estimator/screening.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "common/rotation.h"
#include "common/stats.h"
#include "estimator/joint_constraint.h"

namespace elbowcal {
namespace {

// Hampel filter on one sensor's gyro; replaced sample indices are appended to *spikes. The
// scale is the window's own MAD: smooth motion, even fast motion sampled slowly, keeps a sample
// within about one local MAD of its neighbours' median, a spike does not.
void Despike(std::vector<Eigen::Vector3d>* w,
             const ScreeningParams& p,
             std::vector<size_t>* spikes) {
  const size_t n = w->size();
  if (n < 5) return;
  std::vector<std::pair<size_t, Eigen::Vector3d>> replace;
  for (size_t k = 2; k + 2 < n; ++k) {
    const auto& x = *w;
    Eigen::Vector3d med;
    bool spike = false;
    for (int a = 0; a < 3; ++a) {
      med[a] = Median5(x[k - 2][a], x[k - 1][a], x[k][a], x[k + 1][a], x[k + 2][a]);
      const double mad = 1.4826 * Median5(std::abs(x[k - 2][a] - med[a]),
                                          std::abs(x[k - 1][a] - med[a]),
                                          std::abs(x[k][a] - med[a]),
                                          std::abs(x[k + 1][a] - med[a]),
                                          std::abs(x[k + 2][a] - med[a]));
      spike = spike || std::abs(x[k][a] - med[a]) > std::max(p.spike_mads * mad, p.spike_min_rad_s);
    }
    if (spike) replace.push_back({k, med});
  }
  for (const auto& [k, med] : replace) {
    (*w)[k] = med;
    spikes->push_back(k);
  }
}

}  // namespace

void ScreeningParams::Validate() const {
  auto fail = [](const char* field, const char* why) {
    throw std::invalid_argument(std::string("screening: ") + field + " " + why);
  };
  if (min_held < 1) fail("min_held", "must be >= 1");
  if (!(spike_mads > 0)) fail("spike_mads", "must be > 0");
  if (!(spike_min_rad_s >= 0)) fail("spike_min_rad_s", "must be >= 0");
  if (!(max_rate_mismatch > 0)) fail("max_rate_mismatch", "must be > 0");
  if (!(moving_rate_rad_s >= 0)) fail("moving_rate_rad_s", "must be >= 0");
  if (!(interval_s >= 0)) fail("interval_s", "must be >= 0");
  if (!(max_quat_lag_s >= 0)) fail("max_quat_lag_s", "must be >= 0");
}

namespace {

// the gyro's rotation over dt from rate w0 to w1, in S coordinates at the first: the rate linear
// between the samples, to second order (the trapezoidal rate and the coning term w0 x w1 dt^2 / 12)
Eigen::Quaterniond GyroStep(double dt, const Eigen::Vector3d& w0, const Eigen::Vector3d& w1) {
  const Eigen::Vector3d r = 0.5 * dt * (w0 + w1) + dt * dt / 12 * w0.cross(w1);
  const double angle = r.norm();
  return Eigen::Quaterniond(
      Eigen::AngleAxisd(angle, angle > 0 ? Eigen::Vector3d(r / angle) : Eigen::Vector3d::UnitX()));
}

// from sample j to j + 1
Eigen::Quaterniond GyroStep(const std::vector<double>& t,
                            const std::vector<Eigen::Vector3d>& w,
                            size_t j) {
  return GyroStep(t[j + 1] - t[j], w[j], w[j + 1]);
}

// RateMismatch over intervals that start every 1 / stride_divisor of an interval; an interval is
// moving when it turns by more than min_rotation_rad (<= 0: p.moving_rate_rad_s over its span)
double MismatchWithStride(const std::vector<double>& t,
                          const std::vector<Eigen::Vector3d>& w,
                          const std::vector<Eigen::Quaterniond>& q,
                          const ScreeningParams& p,
                          size_t stride_divisor,
                          double min_rotation_rad) {
  std::vector<double> err, mag;
  // over intervals of about p.interval_s (at least one sample), so that sample-to-sample jitter
  // of the orientations, which differencing divides by dt, does not swamp the comparison
  const size_t n = t.size();
  size_t m = 1;
  if (n >= 2 && t.back() > t.front()) {
    const double dt = (t.back() - t.front()) / (n - 1);
    m = std::max<size_t>(1, static_cast<size_t>(std::lround(p.interval_s / dt)));
  }
  const size_t stride = std::max<size_t>(1, m / stride_divisor);
  for (size_t k = 0; k + m < n; k += stride) {
    if (!(t[k + m] > t[k])) continue;
    // a heading offset that changes (magnetic disturbances) turns the orientation about the
    // vertical without the gyro: only the rotations' horizontal parts are compared
    const Eigen::Vector3d up = (q[k].conjugate() * Eigen::Vector3d::UnitZ()).normalized();
    auto horizontal = [&up](const Eigen::Vector3d& v) {
      return Eigen::Vector3d(v - v.dot(up) * up);
    };
    const double span = t[k + m] - t[k];
    // the gyro's rotation over the interval, in S coordinates at k
    Eigen::Quaterniond dq_gyro = Eigen::Quaterniond::Identity();
    for (size_t j = k; j < k + m; ++j) dq_gyro = dq_gyro * GyroStep(t, w, j);
    const Eigen::Vector3d rg = horizontal(RotationVector(dq_gyro));
    if (rg.norm() < (min_rotation_rad > 0 ? min_rotation_rad : p.moving_rate_rad_s * span))
      continue;
    const Eigen::Vector3d rq = horizontal(RotationVector(q[k].conjugate() * q[k + m]));
    err.push_back((rq - rg).norm());
    mag.push_back(rg.norm());
  }
  // (overlapping intervals count as the independent ones they span)
  if (err.size() * stride < p.min_moving_samples * m) return -1;
  return Median(err) / std::max(Median(mag), 1e-300);
}

// One sensor's held runs bridged; their samples appended to *held.
void BridgeHolds(const std::vector<double>& t,
                 std::vector<Eigen::Vector3d>* w,
                 std::vector<Eigen::Quaterniond>* q,
                 std::vector<Eigen::Vector3d>* acc,
                 std::vector<Eigen::Vector3d>* mag,
                 size_t min_held,
                 std::vector<size_t>* held) {
  const size_t n = w->size();
  auto repeats = [&](size_t k) {
    return (*w)[k] == (*w)[k - 1] && (q->empty() || (*q)[k].coeffs() == (*q)[k - 1].coeffs()) &&
           (acc->empty() || (*acc)[k] == (*acc)[k - 1]) &&
           (mag->empty() || (*mag)[k] == (*mag)[k - 1]);
  };
  for (size_t k = 1; k < n;) {
    if (!repeats(k)) {
      ++k;
      continue;
    }
    size_t end = k;  // the run is [k, end)
    while (end < n && repeats(end)) ++end;
    if (end - k >= min_held && end < n) {
      const size_t a = k - 1;  // the last sample before the hold, and end the first after
      const double span = t[end] - t[a];
      for (size_t i = k; i < end; ++i) {
        const double u = (t[i] - t[a]) / span;
        auto lerp = [&](std::vector<Eigen::Vector3d>* v) {
          if (!v->empty()) (*v)[i] = (1 - u) * (*v)[a] + u * (*v)[end];
        };
        lerp(w);
        lerp(acc);
        lerp(mag);
        if (!q->empty()) (*q)[i] = (*q)[a].slerp(u, (*q)[end]);
        held->push_back(i);
      }
    }
    k = end;
  }
}

// RateMismatch at interval_s, and where that is above the limit at 3 and 10 times it too: the
// smallest. White orientation noise adds a constant to |r_q - r_g| while the rotation grows with
// the interval, so noisy orientations of slow motion agree over longer intervals; a convention
// mistake disagrees at every interval.
double MismatchOverIntervals(const std::vector<double>& t,
                             const std::vector<Eigen::Vector3d>& w,
                             const std::vector<Eigen::Quaterniond>& q,
                             const ScreeningParams& p) {
  double best = MismatchWithStride(t, w, q, p, 1, 0.0);
  for (double factor : {3.0, 10.0}) {
    if (best >= 0 && best <= p.max_rate_mismatch) break;
    ScreeningParams longer = p;
    longer.interval_s = factor * p.interval_s;
    // overlapping intervals (starting every fifth of one), so that a short recording still has
    // enough of them; moving: turning by as much as a moving interval_s does (a slow segment
    // turns enough over the longer interval)
    const double m = MismatchWithStride(t, w, q, longer, 5, p.moving_rate_rad_s * p.interval_s);
    if (m >= 0 && (best < 0 || m < best)) best = m;
  }
  return best;
}

// The quaternions' lag behind the gyro in samples (negative: ahead): MismatchWithStride's
// mismatch (consecutive intervals of p.interval_s) with the gyro shifted, over at most kSamples
// samples, for lags up to p.max_quat_lag_s; the lag where the mismatch falls below two thirds of
// lag 0's and below a quarter, else 0. mismatch[0], [1]: at lag 0 and at the lag (-1: not
// judged).
int QuaternionLag(const std::vector<double>& t,
                  const std::vector<Eigen::Vector3d>& w,
                  const std::vector<Eigen::Quaterniond>& q,
                  const ScreeningParams& p,
                  double mismatch[2]) {
  constexpr size_t kSamples = 20000;
  constexpr double kLimit = 0.25;
  mismatch[0] = mismatch[1] = -1;
  const double dt = UniformSpacing(t);
  if (dt <= 0) return 0;
  const long max_lag = std::lround(p.max_quat_lag_s / dt);
  const size_t n = std::min(t.size(), kSamples);
  const size_t m = std::max<size_t>(1, std::lround(p.interval_s / dt));
  if (max_lag < 1 || n < 2 * max_lag + m + 2) return 0;
  // the gyro's rotation over [j, j + m] from every sample j, shared by the lags; the
  // orientations' over consecutive intervals [k, k + m] of the samples [max_lag, n - max_lag)
  std::vector<Eigen::Vector3d> gyro(n - m);
  std::vector<Eigen::Quaterniond> steps(n - 1);
  for (size_t j = 0; j + 1 < n; ++j) steps[j] = GyroStep(t, w, j);
  for (size_t j = 0; j + m < n; ++j) {
    Eigen::Quaterniond dq = steps[j];
    for (size_t i = j + 1; i < j + m; ++i) dq = dq * steps[i];
    gyro[j] = RotationVector(dq);
  }
  struct Interval {
    size_t k;
    Eigen::Vector3d up, rq;  // the vertical and the orientations' horizontal rotation, S at k
  };
  std::vector<Interval> intervals;
  for (size_t k = max_lag; k + m + max_lag < n; k += m) {
    const Eigen::Vector3d up = (q[k].conjugate() * Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d rq = RotationVector(q[k].conjugate() * q[k + m]);
    intervals.push_back({k, up, rq - rq.dot(up) * up});
  }
  std::vector<double> err, mag;
  auto at = [&](long lag) {
    err.clear();
    mag.clear();
    for (const Interval& i : intervals) {
      const Eigen::Vector3d& g = gyro[i.k + lag];
      const Eigen::Vector3d rg = g - g.dot(i.up) * i.up;
      if (rg.norm() < p.moving_rate_rad_s * m * dt) continue;
      err.push_back((i.rq - rg).norm());
      mag.push_back(rg.norm());
    }
    if (err.size() < p.min_moving_samples) return -1.0;
    return Median(err) / std::max(Median(mag), 1e-300);
  };
  mismatch[0] = at(0);
  if (!(mismatch[0] > 0)) return 0;
  long best = 0;
  double best_mismatch = mismatch[0];
  for (long lag = -max_lag; lag <= max_lag; ++lag) {
    if (lag == 0) continue;
    const double v = at(lag);
    if (v >= 0 && v < best_mismatch) best_mismatch = v, best = lag;
  }
  if (best == 0 || !(best_mismatch < 2.0 / 3 * mismatch[0]) || !(best_mismatch < kLimit)) return 0;
  mismatch[1] = best_mismatch;
  // the gyro `best` rows later matches the quaternion: the quaternions are `-best` rows behind
  return static_cast<int>(-best);
}

// q[k] taken from row k + lag (the quaternions lag rows behind their gyro); the rows beyond
// either end continued from the last one there by the gyro's rotation (trapezoidal rates)
void AlignQuaternions(const std::vector<double>& t,
                      const std::vector<Eigen::Vector3d>& w,
                      int lag,
                      std::vector<Eigen::Quaterniond>* q) {
  const long n = static_cast<long>(q->size());
  if (lag == 0 || std::abs(lag) >= n) return;
  std::vector<Eigen::Quaterniond> out(n);
  for (long k = 0; k < n; ++k)
    if (k + lag >= 0 && k + lag < n) out[k] = (*q)[k + lag];
  for (long k = n - lag; k < n && lag > 0; ++k)
    out[k] = (out[k - 1] * GyroStep(t, w, k - 1)).normalized();
  for (long k = -lag - 1; k >= 0 && lag < 0; --k)
    out[k] = (out[k + 1] * GyroStep(t, w, k).conjugate()).normalized();
  *q = std::move(out);
}

void SortUnique(std::vector<size_t>* v) {
  std::sort(v->begin(), v->end());
  v->erase(std::unique(v->begin(), v->end()), v->end());
}

}  // namespace

double RateMismatch(const std::vector<double>& t,
                    const std::vector<Eigen::Vector3d>& w,
                    const std::vector<Eigen::Quaterniond>& q,
                    const ScreeningParams& p) {
  return MismatchWithStride(t, w, q, p, 1, 0.0);
}

double UnexplainedTurn(double dt,
                       const Eigen::Vector3d& w0,
                       const Eigen::Vector3d& w1,
                       const Eigen::Quaterniond& q0,
                       const Eigen::Quaterniond& q1) {
  return HeadingOf(q1 * (q0 * GyroStep(dt, w0, w1)).conjugate());
}

std::vector<double> UnexplainedHeading(const std::vector<double>& t,
                                       const std::vector<Eigen::Vector3d>& w,
                                       const std::vector<Eigen::Quaterniond>& q,
                                       double gap_s) {
  const size_t n = t.size();
  if (n < 2) return {};
  std::vector<double> eps(n, 0.0);
  for (size_t k = 0; k + 1 < n; ++k) {
    double turn = 0;
    if (t[k + 1] - t[k] <= gap_s)
      turn = UnexplainedTurn(t[k + 1] - t[k], w[k], w[k + 1], q[k], q[k + 1]);
    eps[k + 1] = eps[k] + turn;
  }
  return eps;
}

size_t GyroSaturation::samples() const {
  size_t count = 0;
  for (const auto& [first, last] : runs) count += last - first + 1;
  return count;
}

std::vector<GyroSaturation> FindGyroSaturation(const std::vector<Eigen::Vector3d>& w, int sensor) {
  constexpr double kBand = kSaturationBand;  // within 5 % of the largest |value|
  constexpr double kFlat = kSaturationFlat;  // the step into or out of a run over its mean inner
  constexpr size_t kMinLength = kSaturationMinLength;  // samples of a run
  constexpr size_t kMinRuns = kSaturationMinRuns;
  std::vector<GyroSaturation> found;
  const size_t n = w.size();
  for (int axis = 0; axis < 3; ++axis) {
    GyroSaturation g;
    g.sensor = sensor;
    g.axis = axis;
    for (const Eigen::Vector3d& v : w) g.range_rad_s = std::max(g.range_rad_s, std::abs(v[axis]));
    if (!(g.range_rad_s > 0)) continue;
    auto in_band = [&](size_t k) { return std::abs(w[k][axis]) >= kBand * g.range_rad_s; };
    for (size_t i = 1; i + 1 < n; ++i) {
      if (!in_band(i)) continue;
      size_t j = i;
      while (j + 1 < n && in_band(j + 1)) ++j;
      if (j + 1 < n && j + 1 >= i + kMinLength) {
        // flat inside, steep at its edges: a natural peak's steps grow smoothly towards them
        double inner = 0;
        for (size_t k = i + 1; k <= j; ++k) inner += std::abs(w[k][axis] - w[k - 1][axis]);
        inner /= j - i;
        const double edge =
            std::max(std::abs(w[i][axis] - w[i - 1][axis]), std::abs(w[j + 1][axis] - w[j][axis]));
        if (edge > kFlat * inner) g.runs.emplace_back(i, j);
      }
      i = j;
    }
    if (g.runs.size() >= kMinRuns) found.push_back(std::move(g));
  }
  return found;
}

double SaturationErrorRms(const std::vector<GyroSaturation>& saturation,
                          const Recording& rec,
                          double settle_s) {
  const size_t n = rec.size();
  if (saturation.empty() || n < 2) return 0;
  const double duration = rec.t_s.back() - rec.t_s.front();
  if (!(duration > 0)) return 0;
  double sum_sq = 0;  // of the remaining error over time [rad^2 s]
  for (const GyroSaturation& g : saturation) {
    const std::vector<Eigen::Quaterniond>& q = g.sensor == 1 ? rec.q_E1S1 : rec.q_E2S2;
    const std::vector<Eigen::Vector3d>& w = g.sensor == 1 ? rec.w_S1 : rec.w_S2;
    if (q.size() != n || w.size() != n) continue;
    for (size_t r = 0; r < g.runs.size(); ++r) {
      const size_t begin = g.runs[r].second + 1;
      const size_t next = r + 1 < g.runs.size() ? g.runs[r + 1].first : n - 1;
      size_t end = begin;
      while (end < next && rec.t_s[end] - rec.t_s[begin] < settle_s) ++end;
      if (end <= begin) continue;
      // the correction made by each sample after the run's end, and their sum
      std::vector<Eigen::Vector3d> made(end - begin + 1, Eigen::Vector3d::Zero());
      for (size_t k = begin; k < end; ++k) {
        const double dt = rec.t_s[k + 1] - rec.t_s[k];
        const Eigen::Vector3d turned = RotationVector(q[k].conjugate() * q[k + 1]);
        made[k - begin + 1] = made[k - begin] + turned - 0.5 * (w[k] + w[k + 1]) * dt;
      }
      const Eigen::Vector3d total = made.back();
      for (size_t k = begin; k < end; ++k)
        sum_sq += (total - made[k - begin]).squaredNorm() * (rec.t_s[k + 1] - rec.t_s[k]);
    }
  }
  return std::sqrt(sum_sq / duration);
}

ScreeningResult ScreenRecording(const Recording& rec, const ScreeningParams& p) {
  p.Validate();
  ScreeningResult out;
  out.recording = rec;
  out.gaps = rec.TimeGaps();
  if (!rec.rates_from_orientations) {
    for (int s = 0; s < 2; ++s)
      for (GyroSaturation& g : FindGyroSaturation(s == 0 ? rec.w_S1 : rec.w_S2, s + 1))
        out.saturation.push_back(std::move(g));
  }
  Recording& r = out.recording;
  if (p.bridge_holds) {
    BridgeHolds(r.t_s, &r.w_S1, &r.q_E1S1, &r.acc_S1, &r.mag_S1, p.min_held, &out.held_samples);
    BridgeHolds(r.t_s, &r.w_S2, &r.q_E2S2, &r.acc_S2, &r.mag_S2, p.min_held, &out.held_samples);
    SortUnique(&out.held_samples);
  }
  if (p.despike) {
    Despike(&r.w_S1, p, &out.spike_samples);
    Despike(&r.w_S2, p, &out.spike_samples);
    SortUnique(&out.spike_samples);
  }
  if (!p.check_conventions) return out;

  std::vector<Eigen::Quaterniond>* q[2] = {&r.q_E1S1, &r.q_E2S2};
  const std::vector<Eigen::Vector3d>* w[2] = {&r.w_S1, &r.w_S2};
  for (int s = 0; s < 2 && p.align_quaternions; ++s) {
    out.quat_lag_samples[s] = QuaternionLag(r.t_s, *w[s], *q[s], p, out.quat_lag_mismatch[s]);
    AlignQuaternions(r.t_s, *w[s], out.quat_lag_samples[s], q[s]);
  }
  for (int s = 0; s < 2; ++s) out.rate_mismatch[s] = MismatchOverIntervals(r.t_s, *w[s], *q[s], p);
  const bool bad[2] = {out.rate_mismatch[0] > p.max_rate_mismatch,
                       out.rate_mismatch[1] > p.max_rate_mismatch};
  if (!bad[0] && !bad[1]) return out;

  // the usual mistakes, each tried on the sensors that disagree
  struct Hypothesis {
    Finding mistake;
    bool (*apply)(std::vector<Eigen::Vector3d>*, std::vector<Eigen::Quaterniond>*);
    double time_scale = 1.0;  // the time column's unit in seconds, if not 1
  };
  auto unchanged = [](std::vector<Eigen::Vector3d>*, std::vector<Eigen::Quaterniond>*) {
    return true;
  };
  const Hypothesis hypotheses[] = {
      {Finding::kQuaternionsXyzw,
       [](std::vector<Eigen::Vector3d>*, std::vector<Eigen::Quaterniond>* qs) {
         // read (w, x, y, z) = (x, y, z, w) of the true quaternion
         for (auto& qk : *qs) qk = Eigen::Quaterniond(qk.z(), qk.w(), qk.x(), qk.y());
         return true;
       }},
      {Finding::kQuaternionsConjugated,
       [](std::vector<Eigen::Vector3d>*, std::vector<Eigen::Quaterniond>* qs) {
         for (auto& qk : *qs) qk = qk.conjugate();
         return true;
       }},
      {Finding::kGyroInDegS,
       [](std::vector<Eigen::Vector3d>* ws, std::vector<Eigen::Quaterniond>*) {
         for (auto& wk : *ws) wk *= kDegToRad;
         return true;
       }},
      {Finding::kGyroInEarthFrame,
       [](std::vector<Eigen::Vector3d>* ws, std::vector<Eigen::Quaterniond>* qs) {
         for (size_t k = 0; k < ws->size(); ++k) (*ws)[k] = (*qs)[k].conjugate() * (*ws)[k];
         return true;
       }},
      {Finding::kTimeInMilliseconds, unchanged, 1e-3},
      {Finding::kTimeInMicroseconds, unchanged, 1e-6},
  };
  Finding hint = Finding::kNoConventionExplains;
  // a hypothesis fits when it brings every sensor that disagrees below the limit and halves the
  // worst mismatch (a slowly turning sensor disagrees only a little even when mistaken)
  double worst = 0;
  for (int s = 0; s < 2; ++s)
    if (bad[s]) worst = std::max(worst, out.rate_mismatch[s]);
  for (const Hypothesis& h : hypotheses) {
    bool fits = true;
    double worst_after = 0;
    for (int s = 0; s < 2 && fits; ++s) {
      if (!bad[s]) continue;
      std::vector<Eigen::Vector3d> ws = *w[s];
      std::vector<Eigen::Quaterniond> qs = *q[s];
      h.apply(&ws, &qs);
      std::vector<double> scaled;
      if (h.time_scale != 1.0)
        for (double tk : r.t_s) scaled.push_back(tk * h.time_scale);
      const double m = MismatchOverIntervals(h.time_scale != 1.0 ? scaled : r.t_s, ws, qs, p);
      fits = m >= 0 && m < p.max_rate_mismatch;
      worst_after = std::max(worst_after, m);
    }
    if (fits && worst_after < worst / 2) {
      hint = h.mistake;
      break;
    }
  }
  out.conventions_ok = false;
  out.convention = {"rate_mismatch",
                    std::max(out.rate_mismatch[0], out.rate_mismatch[1]),
                    p.max_rate_mismatch,
                    std::numeric_limits<double>::quiet_NaN(),
                    hint,
                    {{"rate_mismatch_sensor1", out.rate_mismatch[0]},
                     {"rate_mismatch_sensor2", out.rate_mismatch[1]}}};
  return out;
}

}  // namespace elbowcal
