#include "sim/simulator.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <stdexcept>

#include "common/check.h"
#include "common/json_values.h"
#include "common/paths.h"
#include "common/rotation.h"
#include "fusion/orientation_filter.h"
#include "sim/magnetic.h"
#include "sim/motion.h"

namespace elbowcal {
namespace {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// independent random streams, one per kind of randomness
enum class Stream : uint64_t {
  kMotion = 1,
  kMounting = 2,
  kNoise = 3,
  kDisturbance = 4,
  kReference = 5,
  kRawSensors = 6  // accelerometer and magnetometer errors (so that the others keep their draws)
};

std::mt19937_64 MakeStream(uint64_t seed, Stream s) {
  // splitmix64 of (seed, stream) so that neighbouring seeds give unrelated streams
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(s) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return std::mt19937_64(z);
}

// loaded once per process and path; each simulation works on its own copy
const mjModel* CachedModel(const std::string& path) {
  static std::mutex mu;
  static std::map<std::string, ModelPtr> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(path);
  if (it != cache.end()) return it->second.get();
  char error[1000] = "";
  mjModel* m = mj_loadXML(path.c_str(), nullptr, error, sizeof(error));
  if (!m) {
    // MuJoCo's message spans lines: one line of it
    std::string msg = error;
    for (char& c : msg)
      if (c == '\n' || c == '\r') c = ' ';
    while (!msg.empty() && msg.back() == ' ') msg.pop_back();
    throw std::runtime_error(path + ": cannot load MuJoCo model: " + msg);
  }
  return cache.emplace(path, ModelPtr(m)).first->second.get();
}

// the id of a named element the arm model must have; path names the model file in the message
int Id(const mjModel* m, mjtObj type, const char* name, const std::string& path) {
  const int id = mj_name2id(m, type, name);
  if (id < 0)
    throw std::runtime_error(path + ": not the arm model: it has no element '" + name +
                             "' (see models/arm.xml for the names required)");
  return id;
}

Eigen::Quaterniond RandomQuaternion(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}

void SetQuat(mjtNum* dst, const Eigen::Quaterniond& q) {
  dst[0] = q.w(), dst[1] = q.x(), dst[2] = q.y(), dst[3] = q.z();
}

// heading error of one sensor at the sample times [rad]
std::vector<double> HeadingError(const HeadingParams& h,
                                 const std::vector<double>& t,
                                 std::mt19937_64& rng) {
  std::vector<double> d(t.size(), 0.0);
  std::normal_distribution<double> n(0.0, 1.0);
  double walk = 0;
  for (size_t k = 0; k < t.size(); ++k) {
    double v = h.offset_deg;
    if (h.kind == HeadingKind::kNone) v = 0;
    if (h.kind == HeadingKind::kRamp) v += h.rate_deg_s * t[k];
    if (h.kind == HeadingKind::kSinusoid)
      v += h.amplitude_deg * std::sin(2 * kPi * t[k] / h.period_s + h.phase_deg * kDegToRad);
    if (h.kind == HeadingKind::kSteps) {
      // smooth steps (the fusion filter's heading converges within transition_s)
      const double x = t[k] / h.period_s;
      double steps = std::floor(x);
      if (h.transition_s > 0) {
        const double frac = std::clamp((t[k] - steps * h.period_s) / h.transition_s, 0.0, 1.0);
        steps += frac * frac * (3 - 2 * frac) - 1.0;
      }
      v += h.amplitude_deg * std::max(0.0, steps);
    }
    if (h.kind == HeadingKind::kRandomWalk) {
      if (k > 0) walk += h.walk_deg_sqrts * std::sqrt(t[k] - t[k - 1]) * n(rng);
      v += walk;
    }
    d[k] = v * kDegToRad;
  }
  if (h.kind == HeadingKind::kWander && !t.empty()) {
    // a sum of sines with random frequencies and phases, scaled to the range amplitude_deg
    std::uniform_real_distribution<double> freq(std::min(h.wander_low_hz, h.wander_high_hz),
                                                std::max(h.wander_low_hz, h.wander_high_hz));
    std::uniform_real_distribution<double> phase(0.0, 2 * kPi);
    constexpr int kTerms = 8;
    double w[kTerms], p[kTerms];
    for (int i = 0; i < kTerms; ++i) {
      w[i] = 2 * kPi * freq(rng);
      p[i] = phase(rng);
    }
    std::vector<double> x(t.size(), 0.0);
    for (size_t k = 0; k < t.size(); ++k)
      for (int i = 0; i < kTerms; ++i) x[k] += std::sin(w[i] * t[k] + p[i]);
    const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
    const double range = *hi - *lo, mid = 0.5 * (*hi + *lo);
    for (size_t k = 0; k < t.size(); ++k)
      d[k] += (range > 0 ? (x[k] - mid) / range : 0.0) * h.amplitude_deg * kDegToRad;
  }
  if (h.kind == HeadingKind::kJumps && !t.empty()) {
    // jumps at random times (not within a transition of the ends), smooth over transition_s
    std::uniform_real_distribution<double> when(
        t.front() + 1.0, std::max(t.front() + 1.0, t.back() - 1.0 - h.transition_s));
    std::uniform_real_distribution<double> size(h.jump_min_deg,
                                                std::max(h.jump_min_deg, h.jump_max_deg));
    std::bernoulli_distribution sign(0.5);
    for (int j = 0; j < h.jumps; ++j) {
      const double t0 = when(rng), height = (sign(rng) ? 1 : -1) * size(rng);
      for (size_t k = 0; k < t.size(); ++k) {
        const double frac = h.transition_s > 0 ? std::clamp((t[k] - t0) / h.transition_s, 0.0, 1.0)
                                               : (t[k] >= t0 ? 1.0 : 0.0);
        d[k] += height * frac * frac * (3 - 2 * frac) * kDegToRad;
      }
    }
  }
  return d;
}

// the right Jacobian of SO(3): the body angular velocity of Exp(theta(t)) is J_r(theta) theta'
Eigen::Matrix3d RightJacobian(const Eigen::Vector3d& theta) {
  const double a = theta.norm();
  Eigen::Matrix3d K;
  K << 0, -theta.z(), theta.y(), theta.z(), 0, -theta.x(), -theta.y(), theta.x(), 0;
  if (a < 1e-8) return Eigen::Matrix3d::Identity() - 0.5 * K;
  return Eigen::Matrix3d::Identity() - (1 - std::cos(a)) / (a * a) * K +
         (a - std::sin(a)) / (a * a * a) * K * K;
}

// one sensor's error-free signals per sample
struct SensorSignals {
  std::vector<Eigen::Quaterniond>* q_ES;
  std::vector<Eigen::Vector3d>* w_S;
  std::vector<Eigen::Vector3d>* acc_S;
  std::vector<Eigen::Vector3d>* mag_S;
};

// sample k of a sensor turned on its segment by theta (a rotation vector in sensor coordinates)
// at the rate theta': q_ES = q_ES_rigid Exp(theta), w_S = Exp(theta)^T w_S_rigid + J_r(theta)
// theta' (the turn's own accelerations are neglected)
void TurnOnSegment(const Eigen::Vector3d& th,
                   const Eigen::Vector3d& thd,
                   size_t k,
                   const SensorSignals& s) {
  const Eigen::Quaterniond e = AxisAngle(th.norm(), th);
  const Eigen::Matrix3d Rt = e.toRotationMatrix().transpose();
  (*s.q_ES)[k] = ((*s.q_ES)[k] * e).normalized();
  (*s.w_S)[k] = Rt * (*s.w_S)[k] + RightJacobian(th) * thd;
  (*s.acc_S)[k] = Rt * (*s.acc_S)[k];
  (*s.mag_S)[k] = Rt * (*s.mag_S)[k];
}

// A soft pad (PadParams): theta(t) integrated from the rigid site's signals, per axis by RK4
// with the drive interpolated linearly between samples, from rest; then the sensor turned.
void ApplyPad(const PadParams& pad,
              const std::vector<double>& t,
              std::mt19937_64& mount_rng,
              const SensorSignals& s) {
  const size_t n = t.size();
  if (pad.natural_hz <= 0 || n < 3) return;
  const double wn = 2 * kPi * pad.natural_hz, c = 2 * pad.damping_ratio * wn, k2 = wn * wn;
  Eigen::Vector3d f_mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& f : *s.acc_S) f_mean += f / n;
  const Eigen::Vector3d tilt(pad.tilt_per_m_s2[0], pad.tilt_per_m_s2[1], pad.tilt_per_m_s2[2]);
  const Eigen::Vector3d inertial(pad.inertial[0], pad.inertial[1], pad.inertial[2]);
  // the drive per sample: -inertial alpha_S (central differences of the rigid rates) plus the
  // tilt of the site's acceleration about the pad's normal z
  std::vector<Eigen::Vector3d> drive(n);
  const std::vector<Eigen::Vector3d>& w = *s.w_S;
  for (size_t k = 0; k < n; ++k) {
    const size_t lo = k > 0 ? k - 1 : 0, hi = k + 1 < n ? k + 1 : n - 1;
    const Eigen::Vector3d alpha = (w[hi] - w[lo]) / (t[hi] - t[lo]);
    const Eigen::Vector3d f = (*s.acc_S)[k] - f_mean;
    drive[k] = -inertial.cwiseProduct(alpha) + tilt.cwiseProduct(Eigen::Vector3d::UnitZ().cross(f));
  }
  if (pad.drive_rad_s2_sqrthz > 0) {
    // (drawn only when asked for, so that other scenarios keep their draws)
    std::normal_distribution<double> normal(0.0, 1.0);
    const double sigma = pad.drive_rad_s2_sqrthz * std::sqrt((n - 1) / (t.back() - t.front()));
    for (Eigen::Vector3d& d : drive)
      d += sigma * Eigen::Vector3d(normal(mount_rng), normal(mount_rng), normal(mount_rng));
  }
  constexpr int kSubsteps = 4;
  Eigen::Vector3d th = Eigen::Vector3d::Zero(), thd = Eigen::Vector3d::Zero();
  auto accel = [&](const Eigen::Vector3d& x, const Eigen::Vector3d& v, const Eigen::Vector3d& u) {
    return Eigen::Vector3d(u - c * v - k2 * x);
  };
  std::vector<Eigen::Vector3d> theta(n), rate(n);
  theta[0] = th;
  rate[0] = thd;
  for (size_t k = 1; k < n; ++k) {
    const double h = (t[k] - t[k - 1]) / kSubsteps;
    for (int j = 0; j < kSubsteps; ++j) {
      auto u = [&](double frac) {
        return Eigen::Vector3d(drive[k - 1] + (drive[k] - drive[k - 1]) * frac);
      };
      const double f0 = static_cast<double>(j) / kSubsteps, f1 = (j + 1.0) / kSubsteps;
      const double fm = 0.5 * (f0 + f1);
      const Eigen::Vector3d a1 = accel(th, thd, u(f0));
      const Eigen::Vector3d a2 = accel(th + 0.5 * h * thd, thd + 0.5 * h * a1, u(fm));
      const Eigen::Vector3d a3 =
          accel(th + 0.5 * h * (thd + 0.5 * h * a1), thd + 0.5 * h * a2, u(fm));
      const Eigen::Vector3d a4 = accel(th + h * (thd + 0.5 * h * a2), thd + h * a3, u(f1));
      th += h * thd + h * h / 6 * (a1 + a2 + a3);
      thd += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
    }
    theta[k] = th;
    rate[k] = thd;
  }
  for (size_t k = 0; k < n; ++k) TurnOnSegment(theta[k], rate[k], k, s);
}

// soft tissue and loose mounts: theta(t), theta'(t) of the sensor's rotation on its segment
// (a rotation vector in sensor coordinates, q_ES = q_ES_rigid Exp(theta))
struct Wobble {
  Eigen::Vector3d soft_axis = Eigen::Vector3d::Zero();  // rad per rad of joint deviation
  double joint_mean = 0;
  struct Term {
    Eigen::Vector3d axis;
    double a, w, p;
  };
  std::vector<Term> loose;
  bool active() const { return soft_axis.squaredNorm() > 0 || !loose.empty(); }
  // turns one sensor's error-free signals (TurnOnSegment)
  void Apply(const std::vector<double>& t,
             const std::vector<double>& joint_deg,
             const std::vector<double>& joint_rate_rad_s,
             SensorSignals signals) const {
    if (!active()) return;
    for (size_t k = 0; k < t.size(); ++k) {
      Eigen::Vector3d th, thd;
      Eval(t[k], joint_deg[k] * kDegToRad, joint_rate_rad_s[k], &th, &thd);
      TurnOnSegment(th, thd, k, signals);
    }
  }
  void Eval(
      double t, double joint, double joint_rate, Eigen::Vector3d* th, Eigen::Vector3d* thd) const {
    *th = soft_axis * (joint - joint_mean);
    *thd = soft_axis * joint_rate;
    for (const Term& l : loose) {
      *th += l.axis * (l.a * std::sin(l.w * t + l.p));
      *thd += l.axis * (l.a * l.w * std::cos(l.w * t + l.p));
    }
  }
};

Wobble MakeWobble(const SensorMount& m,
                  const std::vector<double>& joint_deg,
                  std::mt19937_64& rng) {
  Wobble w;
  std::normal_distribution<double> n(0.0, 1.0);
  auto direction = [&] { return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized(); };
  if (m.soft_tissue_deg > 0) {
    w.soft_axis = direction() * (m.soft_tissue_deg / 90.0);
    double mean = 0;
    for (double q : joint_deg) mean += q;
    w.joint_mean = joint_deg.empty() ? 0 : mean / joint_deg.size() * kDegToRad;
  }
  if (m.loose_deg > 0) {
    // six sines, frequencies uniform in [bandwidth / 10, bandwidth], RMS angle loose_deg
    std::uniform_real_distribution<double> f(0.1 * m.loose_bandwidth_hz, m.loose_bandwidth_hz),
        p(0.0, 2 * kPi);
    constexpr int kTerms = 6;
    for (int i = 0; i < kTerms; ++i)
      w.loose.push_back({direction(),
                         m.loose_deg * kDegToRad * std::sqrt(2.0 / kTerms),
                         2 * kPi * f(rng),
                         p(rng)});
  }
  return w;
}

// thread-local record of MuJoCo warnings, which the library reports through a global hook
thread_local std::string g_mujoco_warning;
void OnMujocoWarning(const char* msg) { g_mujoco_warning = msg; }

// The arm model with the scenario's geometry and the sensors' mountings (drawn from the
// mounting stream where random) applied to a private copy; the mountings and axes into truth.
ModelPtr MountedArm(const Scenario& sc,
                    const std::string& model_path,
                    std::mt19937_64& mount_rng,
                    Truth* truth) {
  ModelPtr m(mj_copyModel(nullptr, CachedModel(model_path)));
  const int b_elbow = Id(m.get(), mjOBJ_BODY, "elbow", model_path);
  const int b_forearm = Id(m.get(), mjOBJ_BODY, "forearm", model_path);
  const int s_imu1 = Id(m.get(), mjOBJ_SITE, "imu1", model_path);
  const int s_imu2 = Id(m.get(), mjOBJ_SITE, "imu2", model_path);
  if (m->nq != kNumJoints || m->nv != kNumJoints)
    throw std::runtime_error(model_path + ": not the arm model: " + std::to_string(kNumJoints) +
                             " hinge joints needed, it has " + std::to_string(m->nq) +
                             " position coordinates");

  m->body_pos[3 * b_elbow + 1] = -sc.model.upper_arm_length_m;
  SetQuat(m->body_quat + 4 * b_forearm,
          AxisAngle(sc.model.carrying_angle_deg * kDegToRad, Eigen::Vector3d::UnitX()));

  std::uniform_real_distribution<double> azimuth(-kPi, kPi);
  auto mount = [&](const SensorMount& p,
                   int site,
                   double segment_length,
                   const Eigen::Vector3d& j,
                   Eigen::Quaterniond& q_BS,
                   Eigen::Vector3d& j_S) {
    // the site sits on the skin: distance from the distal joint along -y, radial offset around y
    const double phi = sc.mounting.mode == MountingMode::kRandom ? azimuth(mount_rng) : 0.0;
    q_BS = sc.mounting.mode == MountingMode::kRandom
               ? RandomQuaternion(mount_rng)
               : Eigen::Quaterniond(p.quat[0], p.quat[1], p.quat[2], p.quat[3]).normalized();
    m->site_pos[3 * site + 0] = p.radial_offset_m * std::sin(phi);
    m->site_pos[3 * site + 1] = -(segment_length - p.distance_from_distal_m);
    m->site_pos[3 * site + 2] = p.radial_offset_m * std::cos(phi);
    SetQuat(m->site_quat + 4 * site, q_BS);
    j_S = q_BS.conjugate() * j;
  };
  mount(sc.mounting.s1,
        s_imu1,
        sc.model.upper_arm_length_m,
        Eigen::Vector3d::UnitZ(),
        truth->q_B1S1,
        truth->j1_S1);
  mount(sc.mounting.s2,
        s_imu2,
        sc.model.forearm_length_m,
        Eigen::Vector3d::UnitY(),
        truth->q_B2S2,
        truth->j2_S2);
  truth->carrying_angle_deg = sc.model.carrying_angle_deg;
  return m;
}

// The motion's kinematics and the error-free sensor readings per sample into truth: MuJoCo's
// sensors, the room's magnetic field (the earth's through MuJoCo's magnetometer, the
// disturbances added).
void RecordKinematics(const Scenario& sc,
                      const std::string& model_path,
                      const Motion& motion,
                      size_t n,
                      mjModel* m,
                      Truth* truth) {
  const double dt = 1.0 / sc.motion.rate_hz;
  const MagneticField field(sc.magnetic);
  for (int i = 0; i < 3; ++i) m->opt.magnetic[i] = field.earth_W()[i];
  const int s_imu1 = Id(m, mjOBJ_SITE, "imu1", model_path);
  const int s_imu2 = Id(m, mjOBJ_SITE, "imu2", model_path);
  auto disturbance_S = [&](const mjData* data, int site) {
    if (field.dipoles() == 0) return Eigen::Vector3d(Eigen::Vector3d::Zero());
    const Eigen::Vector3d p_W(
        data->site_xpos[3 * site], data->site_xpos[3 * site + 1], data->site_xpos[3 * site + 2]);
    const Eigen::Map<const Eigen::Matrix<mjtNum, 3, 3, Eigen::RowMajor>> R_WS(data->site_xmat +
                                                                              9 * site);
    return Eigen::Vector3d(R_WS.transpose() * field.DisturbanceAt(p_W));
  };
  auto sensor_adr = [&](const char* name) {
    return m->sensor_adr[Id(m, mjOBJ_SENSOR, name, model_path)];
  };
  const int a_gyr1 = sensor_adr("gyr1"), a_acc1 = sensor_adr("acc1"), a_mag1 = sensor_adr("mag1"),
            a_quat1 = sensor_adr("quat1"), a_gyr2 = sensor_adr("gyr2"), a_acc2 = sensor_adr("acc2"),
            a_mag2 = sensor_adr("mag2"), a_quat2 = sensor_adr("quat2");

  DataPtr d(mj_makeData(m));
  truth->t_s.resize(n);
  for (size_t k = 0; k < n; ++k) {
    const double t = k * dt;
    truth->t_s[k] = t;
    const JointState js = motion.Evaluate(t);
    for (int j = 0; j < kNumJoints; ++j) {
      d->qpos[j] = js.q[j];
      d->qvel[j] = js.qd[j];
      d->qacc[j] = js.qdd[j];
    }
    mj_fwdPosition(m, d.get());
    mj_sensorPos(m, d.get());
    mj_fwdVelocity(m, d.get());
    mj_sensorVel(m, d.get());
    mj_sensorAcc(m, d.get());
    const mjtNum* s = d->sensordata;
    auto vec = [&](int a) { return Eigen::Vector3d(s[a], s[a + 1], s[a + 2]); };
    auto quat = [&](int a) {
      return Eigen::Quaterniond(s[a], s[a + 1], s[a + 2], s[a + 3]).normalized();
    };
    truth->w_S1.push_back(vec(a_gyr1));
    truth->w_S2.push_back(vec(a_gyr2));
    truth->acc_S1.push_back(vec(a_acc1));
    truth->acc_S2.push_back(vec(a_acc2));
    truth->p_WS1.emplace_back(
        d->site_xpos[3 * s_imu1], d->site_xpos[3 * s_imu1 + 1], d->site_xpos[3 * s_imu1 + 2]);
    truth->p_WS2.emplace_back(
        d->site_xpos[3 * s_imu2], d->site_xpos[3 * s_imu2 + 1], d->site_xpos[3 * s_imu2 + 2]);
    truth->mag_S1.push_back(vec(a_mag1) + disturbance_S(d.get(), s_imu1));
    truth->mag_S2.push_back(vec(a_mag2) + disturbance_S(d.get(), s_imu2));
    truth->q_ES1.push_back(quat(a_quat1));
    truth->q_ES2.push_back(quat(a_quat2));
    truth->fe_deg.push_back(js.q[kFe] * kRadToDeg);
    truth->ps_deg.push_back(js.q[kPs] * kRadToDeg);
    truth->fe_rate_rad_s.push_back(js.qd[kFe]);
    truth->ps_rate_rad_s.push_back(js.qd[kPs]);
    truth->carrying_deg.push_back(sc.model.carrying_angle_deg);
  }
  for (int w = 0; w < mjNWARNING; ++w) {
    if (d->warning[w].number > 0)
      throw std::runtime_error("MuJoCo warning during simulation: " + g_mujoco_warning);
  }
}

// the accelerometers' and magnetometers' readings with their errors (for a fusion filter)
struct RawReadings {
  std::vector<Eigen::Vector3d> acc1, acc2, mag1, mag2;
};
RawReadings ReadRawSensors(const Scenario& sc,
                           const Truth& truth,
                           std::normal_distribution<double>& normal,
                           std::mt19937_64& raw_rng) {
  RawReadings raw;
  auto rvec = [&] { return Eigen::Vector3d(normal(raw_rng), normal(raw_rng), normal(raw_rng)); };
  const AccelerometerParams& pa = sc.sensors.accelerometer;
  const MagnetometerParams& pm = sc.sensors.magnetometer;
  const Eigen::Vector3d ba1 = pa.bias_m_s2 * rvec(), ba2 = pa.bias_m_s2 * rvec();
  const Eigen::Vector3d bm1 = pm.bias_ut * rvec(), bm2 = pm.bias_ut * rvec();
  const double sa = pa.noise_density_m_s2_sqrthz * std::sqrt(sc.motion.rate_hz);
  const double sm = pm.noise_density_ut_sqrthz * std::sqrt(sc.motion.rate_hz);
  for (size_t k = 0; k < truth.t_s.size(); ++k) {
    raw.acc1.push_back(truth.acc_S1[k] + ba1 + sa * rvec());
    raw.acc2.push_back(truth.acc_S2[k] + ba2 + sa * rvec());
    raw.mag1.push_back(truth.mag_S1[k] + bm1 + sm * rvec());
    raw.mag2.push_back(truth.mag_S2[k] + bm2 + sm * rvec());
  }
  return raw;
}

// The gyros with bias, bias walk and white noise, and the orientations with the heading errors
// d1, d2 and a correlated inclination error (noise stream), into the recording; the errors
// into truth.
void ReadGyrosAndOrientations(const Scenario& sc,
                              const std::vector<double>& d1,
                              const std::vector<double>& d2,
                              std::normal_distribution<double>& normal,
                              std::mt19937_64& noise_rng,
                              Truth* truth,
                              Recording* r) {
  const size_t n = truth->t_s.size();
  const double dt = 1.0 / sc.motion.rate_hz;
  const GyroParams& g = sc.sensors.gyro;
  auto nvec = [&] {
    return Eigen::Vector3d(normal(noise_rng), normal(noise_rng), normal(noise_rng));
  };
  Eigen::Vector3d walk1 = Eigen::Vector3d::Zero(), walk2 = Eigen::Vector3d::Zero();
  Eigen::Vector2d incl1 = Eigen::Vector2d::Zero(), incl2 = Eigen::Vector2d::Zero();
  const double sigma_w = g.noise_density_rad_s_sqrthz * std::sqrt(sc.motion.rate_hz);
  const double sigma_walk = g.bias_walk_rad_s2_sqrthz * std::sqrt(dt);
  const double phi = std::exp(-dt / sc.sensors.orientation.correlation_s);
  const double sigma_incl = sc.sensors.orientation.inclination_deg * kDegToRad;
  const double drive = sigma_incl * std::sqrt(1 - phi * phi);
  auto draw_incl = [&](Eigen::Vector2d& e, bool first) {
    const Eigen::Vector2d z(normal(noise_rng), normal(noise_rng));
    e = first ? Eigen::Vector2d(sigma_incl * z) : Eigen::Vector2d(phi * e + drive * z);
    return AxisAngle(e.norm(), Eigen::Vector3d(e.x(), e.y(), 0));
  };
  r->t_s = truth->t_s;
  for (size_t k = 0; k < n; ++k) {
    if (k > 0) {
      walk1 += sigma_walk * nvec();
      walk2 += sigma_walk * nvec();
    }
    r->w_S1.push_back(truth->w_S1[k] + truth->gyro_bias1_rad_s + walk1 + sigma_w * nvec());
    r->w_S2.push_back(truth->w_S2[k] + truth->gyro_bias2_rad_s + walk2 + sigma_w * nvec());
    const Eigen::Quaterniond e1 = draw_incl(incl1, k == 0), e2 = draw_incl(incl2, k == 0);
    r->q_E1S1.push_back((Rz(d1[k]) * e1 * truth->q_ES1[k]).normalized());
    r->q_E2S2.push_back((Rz(d2[k]) * e2 * truth->q_ES2[k]).normalized());
    truth->delta1_deg.push_back(d1[k] * kRadToDeg);
    truth->delta2_deg.push_back(d2[k] * kRadToDeg);
    truth->delta_deg.push_back((d1[k] - d2[k]) * kRadToDeg);
    truth->incl1_err_deg.push_back(incl1.norm() * kRadToDeg);
    truth->incl2_err_deg.push_back(incl2.norm() * kRadToDeg);
  }
}

// Artefacts: Poisson dropouts (every signal of the sensor held) and gyro spikes per sensor
// (noise stream), and the scenario's one spike at a given time.
void AddArtifacts(const Scenario& sc,
                  std::normal_distribution<double>& normal,
                  std::mt19937_64& noise_rng,
                  Recording* r,
                  RawReadings* raw,
                  Truth* truth) {
  const ArtifactParams& a = sc.sensors.artifacts;
  const size_t n = r->t_s.size();
  const double dt = 1.0 / sc.motion.rate_hz;
  auto nvec = [&] {
    return Eigen::Vector3d(normal(noise_rng), normal(noise_rng), normal(noise_rng));
  };
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (int sensor = 0; sensor < 2; ++sensor) {
    std::vector<Eigen::Vector3d>& w = sensor == 0 ? r->w_S1 : r->w_S2;
    std::vector<Eigen::Quaterniond>& q = sensor == 0 ? r->q_E1S1 : r->q_E2S2;
    std::vector<Eigen::Vector3d>& acc = sensor == 0 ? raw->acc1 : raw->acc2;
    std::vector<Eigen::Vector3d>& mag = sensor == 0 ? raw->mag1 : raw->mag2;
    auto hold = [&](size_t k) {
      w[k] = w[k - 1];
      q[k] = q[k - 1];
      if (!acc.empty()) acc[k] = acc[k - 1], mag[k] = mag[k - 1];
      ++truth->artifact_samples;
    };
    size_t hold_until = 0;
    for (size_t k = 1; k < n; ++k) {
      if (k < hold_until) {
        hold(k);
        continue;
      }
      if (a.dropouts_per_s > 0 && uni(noise_rng) < a.dropouts_per_s * dt) {
        hold_until = k + static_cast<size_t>(std::lround(a.dropout_s / dt));
        hold(k);
        continue;
      }
      if (a.spikes_per_s > 0 && uni(noise_rng) < a.spikes_per_s * dt) {
        w[k] += a.spike_rad_s * nvec().normalized();
        ++truth->artifact_samples;
      }
    }
  }
  if (a.spike_at_s >= 0) {
    const size_t k = std::min(n - 1, static_cast<size_t>(std::lround(a.spike_at_s / dt)));
    r->w_S1[k] += a.spike_rad_s * Eigen::Vector3d(1, 1, 1).normalized();
    ++truth->artifact_samples;
  }
}

// The orientations from this project's fusion filter on the raw readings (6D, or 9D with the
// magnetometers): their heading and inclination errors emerge and go into truth.
void FuseOrientations(const Scenario& sc, RawReadings&& raw, Recording* r, Truth* truth) {
  const size_t n = r->t_s.size();
  const double dt = 1.0 / sc.motion.rate_hz;
  const bool nine = sc.sensors.orientation.source == OrientationSource::kFusion9d;
  truth->orientation_source = OrientationSourceName(sc.sensors.orientation.source);
  r->acc_S1 = std::move(raw.acc1), r->acc_S2 = std::move(raw.acc2);
  r->mag_S1 = std::move(raw.mag1), r->mag_S2 = std::move(raw.mag2);
  for (int sensor = 0; sensor < 2; ++sensor) {
    const auto& w = sensor == 0 ? r->w_S1 : r->w_S2;
    const auto& acc = sensor == 0 ? r->acc_S1 : r->acc_S2;
    const auto& mag = sensor == 0 ? r->mag_S1 : r->mag_S2;
    const auto& q_true = sensor == 0 ? truth->q_ES1 : truth->q_ES2;
    auto& q = sensor == 0 ? r->q_E1S1 : r->q_E2S2;
    auto& delta = sensor == 0 ? truth->delta1_deg : truth->delta2_deg;
    auto& incl = sensor == 0 ? truth->incl1_err_deg : truth->incl2_err_deg;
    // warm started, as a filter that was running before the trial began
    fusion::FilterParams filter;
    filter.tau_mag_s = sc.sensors.orientation.mag_tau_s;
    filter.mag_disturbance_rejection = sc.sensors.orientation.mag_rejection;
    q = fusion::FuseOffline(w, acc, nine ? &mag : nullptr, dt, filter);
    double previous = 0;
    for (size_t k = 0; k < n; ++k) {
      // q_err = Rz(delta) q_incl, q_incl about a horizontal axis (swing-twist): delta is the
      // twist, the inclination error the swing's angle
      const Eigen::Quaterniond e = (q[k] * q_true[k].conjugate()).normalized();
      const double heading = HeadingOf(e);
      // continuous over the trial (unwrapped)
      const double value = k == 0 ? heading : previous + WrapPi(heading - previous);
      delta[k] = value * kRadToDeg;
      previous = value;
      incl[k] = InclinationOf(e) * kRadToDeg;
    }
  }
  for (size_t k = 0; k < n; ++k) truth->delta_deg[k] = truth->delta1_deg[k] - truth->delta2_deg[k];
}

// The optical reference: the true angles with noise (reference stream), occluded markers
// (after the noise, so that occlusions leave the other samples' noise as it was) NaN.
void AddReference(const Scenario& sc,
                  const Truth& truth,
                  std::normal_distribution<double>& normal,
                  std::mt19937_64& ref_rng,
                  Recording* r) {
  const size_t n = r->t_s.size();
  const double dt = 1.0 / sc.motion.rate_hz;
  r->has_reference = true;
  for (size_t k = 0; k < n; ++k) {
    const double s = sc.reference.noise_deg;
    r->ref_fe_deg.push_back(truth.fe_deg[k] + s * normal(ref_rng));
    r->ref_carrying_deg.push_back(truth.carrying_deg[k] + s * normal(ref_rng));
    r->ref_ps_deg.push_back(truth.ps_deg[k] + s * normal(ref_rng));
  }
  const ReferenceParams& rp = sc.reference;
  if (rp.occlusions_per_s > 0 || rp.occluded_start_s > 0) {
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    size_t occluded_until = 0;
    for (size_t k = 0; k < n; ++k) {
      if (k >= occluded_until && rp.occlusions_per_s > 0 && uni(ref_rng) < rp.occlusions_per_s * dt)
        occluded_until = k + std::max<size_t>(1, std::lround(rp.occlusion_s / dt));
      if (k < occluded_until || r->t_s[k] - r->t_s[0] < rp.occluded_start_s)
        r->ref_fe_deg[k] = r->ref_carrying_deg[k] = r->ref_ps_deg[k] = nan;
    }
  }
}

// Gaps: rows lost after everything else (an on-sensor filter ran through them), never at the
// ends (a recording starts and stops with a sample); the truth loses the same rows.
void DropGaps(const Scenario& sc, std::mt19937_64& noise_rng, Recording* r, Truth* truth) {
  const ArtifactParams& a = sc.sensors.artifacts;
  const size_t n = r->t_s.size();
  const double dt = 1.0 / sc.motion.rate_hz;
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<size_t> keep;
  keep.reserve(n);
  size_t lost_until = 0;
  for (size_t k = 0; k < n; ++k) {
    if (k > 0 && k + 1 < n && k >= lost_until && uni(noise_rng) < a.gaps_per_s * dt)
      lost_until = std::min(n - 1, k + std::max<size_t>(1, std::lround(a.gap_s / dt)));
    if (k < lost_until) continue;
    keep.push_back(k);
  }
  truth->gap_samples = n - keep.size();
  *r = r->Select(keep);
  auto select = [&](auto* v) { *v = SelectIndices(*v, keep); };
  select(&truth->t_s);
  select(&truth->fe_deg), select(&truth->carrying_deg), select(&truth->ps_deg);
  select(&truth->fe_rate_rad_s), select(&truth->ps_rate_rad_s);
  select(&truth->delta1_deg), select(&truth->delta2_deg), select(&truth->delta_deg);
  select(&truth->incl1_err_deg), select(&truth->incl2_err_deg);
  select(&truth->q_ES1), select(&truth->q_ES2);
  select(&truth->w_S1), select(&truth->w_S2);
  select(&truth->acc_S1), select(&truth->acc_S2);
  select(&truth->mag_S1), select(&truth->mag_S2);
  select(&truth->p_WS1), select(&truth->p_WS2);
}

}  // namespace

std::string DefaultModelPath() {
  if (const char* env = std::getenv("ELBOWCAL_MODEL")) return env;
  return FindDataFile("models/arm.xml");
}

// Each step draws from its own stream (or, in the noise stream, in a fixed order: the gyros
// and orientations, the artefacts, the gaps), so that a scenario's other draws stay as they
// were when one part is switched on.
Simulation Simulate(const Scenario& sc) {
  sc.Validate();
  static std::once_flag hook;
  std::call_once(hook, [] { mju_user_warning = OnMujocoWarning; });
  g_mujoco_warning.clear();

  auto seed_of = [&](int64_t override_seed) {
    return override_seed >= 0 ? static_cast<uint64_t>(override_seed) : sc.seed;
  };
  std::mt19937_64 motion_rng = MakeStream(seed_of(sc.seeds.motion), Stream::kMotion);
  std::mt19937_64 mount_rng = MakeStream(seed_of(sc.seeds.mounting), Stream::kMounting);
  std::mt19937_64 noise_rng = MakeStream(seed_of(sc.seeds.noise), Stream::kNoise);
  std::mt19937_64 dist_rng = MakeStream(seed_of(sc.seeds.disturbance), Stream::kDisturbance);
  std::mt19937_64 ref_rng = MakeStream(sc.seed, Stream::kReference);
  std::mt19937_64 raw_rng = MakeStream(seed_of(sc.seeds.noise), Stream::kRawSensors);

  const std::unique_ptr<Motion> motion = MakeMotion(sc, motion_rng);
  const double duration = motion->duration_s();
  const double dt = 1.0 / sc.motion.rate_hz;
  const size_t n = static_cast<size_t>(std::floor(duration * sc.motion.rate_hz + 1e-9)) + 1;
  if (n < kMinRecordingSamples)
    throw ConfigError("<scenario>", "motion.duration_s", "trial too short for a recording");

  const std::string model_path = sc.model.file.empty() ? DefaultModelPath() : sc.model.file;
  Truth truth;
  const ModelPtr m = MountedArm(sc, model_path, mount_rng, &truth);
  RecordKinematics(sc, model_path, *motion, n, m.get(), &truth);

  // soft tissue and loose mounts (mounting stream, drawn only when asked for, so that other
  // scenarios keep their draws): the sensors turn on their segments
  const Wobble wobble1 = MakeWobble(sc.mounting.s1, truth.fe_deg, mount_rng);
  const Wobble wobble2 = MakeWobble(sc.mounting.s2, truth.ps_deg, mount_rng);
  const SensorSignals sensor1{&truth.q_ES1, &truth.w_S1, &truth.acc_S1, &truth.mag_S1};
  const SensorSignals sensor2{&truth.q_ES2, &truth.w_S2, &truth.acc_S2, &truth.mag_S2};
  // soft pads, driven by the rigid site's motion (no draws)
  ApplyPad(sc.mounting.s1.pad, truth.t_s, mount_rng, sensor1);
  ApplyPad(sc.mounting.s2.pad, truth.t_s, mount_rng, sensor2);
  wobble1.Apply(truth.t_s, truth.fe_deg, truth.fe_rate_rad_s, sensor1);
  wobble2.Apply(truth.t_s, truth.ps_deg, truth.ps_rate_rad_s, sensor2);

  // heading disturbance
  HeadingParams h1 = sc.heading.s1, h2 = sc.heading.s2;
  if (sc.heading.preset == HeadingPreset::kPaperWorstCase) {
    h1 = HeadingParams{};
    h2 = HeadingParams{};
    h2.kind = HeadingKind::kRamp;
    h2.rate_deg_s = 80.0 / std::max(duration, dt);
  }
  const std::vector<double> d1 = HeadingError(h1, truth.t_s, dist_rng);
  const std::vector<double> d2 = HeadingError(h2, truth.t_s, dist_rng);

  // one normal distribution for the sensor and reference streams: it keeps the second value of
  // each pair it draws, which the next draw returns whatever the stream, so the order of the
  // draws below is part of every scenario's numbers
  std::normal_distribution<double> normal(0.0, 1.0);
  auto gyro_bias = [&] {
    const double s = sc.sensors.gyro.bias_rad_s;
    return Eigen::Vector3d(
        s * Eigen::Vector3d(normal(noise_rng), normal(noise_rng), normal(noise_rng)));
  };
  truth.gyro_bias1_rad_s = gyro_bias();
  truth.gyro_bias2_rad_s = gyro_bias();
  const bool fused = sc.sensors.orientation.source != OrientationSource::kInjected;
  RawReadings raw;
  if (fused) raw = ReadRawSensors(sc, truth, normal, raw_rng);
  Simulation out;
  Recording& r = out.recording;
  ReadGyrosAndOrientations(sc, d1, d2, normal, noise_rng, &truth, &r);
  AddArtifacts(sc, normal, noise_rng, &r, &raw, &truth);
  if (fused) FuseOrientations(sc, std::move(raw), &r, &truth);
  if (sc.sensors.orientation.quat_order == QuatOrder::kXyzw) {
    // the columns w, x, y, z hold x, y, z, w
    for (auto* qs : {&r.q_E1S1, &r.q_E2S2})
      for (Eigen::Quaterniond& q : *qs) q = Eigen::Quaterniond(q.x(), q.y(), q.z(), q.w());
  }
  if (sc.reference.enabled) AddReference(sc, truth, normal, ref_rng, &r);
  if (sc.sensors.artifacts.gaps_per_s > 0) DropGaps(sc, noise_rng, &r, &truth);
  truth.reference_missing = r.ReferenceMissing();
  out.truth = std::move(truth);
  return out;
}

std::string TruthToJson(const Truth& t, const Scenario& sc) {
  using nlohmann::json;
  json j;
  j["scenario"] = sc.name;
  j["seed"] = sc.seed;
  j["j1"] = JsonVector<json>(t.j1_S1);
  j["j2"] = JsonVector<json>(t.j2_S2);
  j["carrying_angle_deg"] = t.carrying_angle_deg;
  j["q_B1S1"] = JsonQuaternion<json>(t.q_B1S1);
  j["q_B2S2"] = JsonQuaternion<json>(t.q_B2S2);
  j["gyro_bias1_rad_s"] = JsonVector<json>(t.gyro_bias1_rad_s);
  j["gyro_bias2_rad_s"] = JsonVector<json>(t.gyro_bias2_rad_s);
  j["artifact_samples"] = t.artifact_samples;
  j["gap_samples"] = t.gap_samples;
  j["reference_missing"] = t.reference_missing;
  j["t"] = t.t_s;
  j["fe_deg"] = t.fe_deg;
  j["carrying_deg"] = t.carrying_deg;
  j["ps_deg"] = t.ps_deg;
  j["delta1_deg"] = t.delta1_deg;
  j["delta2_deg"] = t.delta2_deg;
  j["delta_deg"] = t.delta_deg;
  j["orientation_source"] = t.orientation_source;
  j["incl1_err_deg"] = t.incl1_err_deg;
  j["incl2_err_deg"] = t.incl2_err_deg;
  return j.dump(1);
}

Truth TruthFromJson(const std::string& path) {
  using nlohmann::json;
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open truth file");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw InputError(path, 0, "", std::string("not valid JSON: ") + e.what());
  }
  Truth t;
  auto need = [&](const char* key) -> const json& {
    if (!j.contains(key)) throw InputError(path, 0, key, "missing key");
    return j[key];
  };
  try {
    auto v3 = [&](const char* key) {
      const json& a = need(key);
      return Eigen::Vector3d(a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>());
    };
    auto q4 = [&](const char* key) {
      const json& a = need(key);
      return Eigen::Quaterniond(a.at(0).get<double>(),
                                a.at(1).get<double>(),
                                a.at(2).get<double>(),
                                a.at(3).get<double>());
    };
    t.j1_S1 = v3("j1");
    t.j2_S2 = v3("j2");
    t.q_B1S1 = q4("q_B1S1");
    t.q_B2S2 = q4("q_B2S2");
    t.carrying_angle_deg = need("carrying_angle_deg").get<double>();
    t.t_s = need("t").get<std::vector<double>>();
    t.fe_deg = need("fe_deg").get<std::vector<double>>();
    t.carrying_deg = need("carrying_deg").get<std::vector<double>>();
    t.ps_deg = need("ps_deg").get<std::vector<double>>();
    t.delta1_deg = need("delta1_deg").get<std::vector<double>>();
    t.delta2_deg = need("delta2_deg").get<std::vector<double>>();
    t.delta_deg = need("delta_deg").get<std::vector<double>>();
    // written since the fusion sources came: optional, so that older truth files still read
    if (j.contains("orientation_source"))
      t.orientation_source = j["orientation_source"].get<std::string>();
    if (j.contains("incl1_err_deg"))
      t.incl1_err_deg = j["incl1_err_deg"].get<std::vector<double>>();
    if (j.contains("incl2_err_deg"))
      t.incl2_err_deg = j["incl2_err_deg"].get<std::vector<double>>();
  } catch (const json::exception& e) {
    throw InputError(path, 0, "", std::string("wrong type: ") + e.what());
  }
  const size_t n = t.t_s.size();
  for (const auto* v : {&t.fe_deg, &t.carrying_deg, &t.ps_deg, &t.delta_deg})
    if (v->size() != n) throw InputError(path, 0, "", "per-sample arrays differ in length");
  return t;
}

std::vector<fusion::ClippedRun> ClipGyroAxis(std::vector<Eigen::Vector3d>* w_S,
                                             int axis,
                                             double range_rad_s) {
  std::vector<fusion::ClippedRun> runs;
  for (size_t k = 0; k < w_S->size(); ++k) {
    double& w = (*w_S)[k][axis];
    if (std::abs(w) < range_rad_s) continue;
    w = std::clamp(w, -range_rad_s, range_rad_s);
    if (!runs.empty() && runs.back().last + 1 == k)
      runs.back().last = k;
    else
      runs.push_back({k, k, axis});
  }
  return runs;
}

}  // namespace elbowcal
