#include "runner/metrics.h"

#include <cmath>
#include <limits>

#include "common/rotation.h"
#include "common/stats.h"

namespace elbowcal {

std::vector<std::pair<std::string, double>> TrialMetrics::Columns() const {
  return {{"axis1_err_deg", axis1_err_deg},
          {"axis2_err_deg", axis2_err_deg},
          {"delta_rms_deg", delta_rms_deg},
          {"delta_max_deg", delta_max_deg},
          {"fe_offset_deg", fe_offset_deg},
          {"fe_std_deg", fe_std_deg},
          {"fe_rms_deg", fe_rms_deg},
          {"ps_offset_deg", ps_offset_deg},
          {"ps_std_deg", ps_std_deg},
          {"ps_rms_deg", ps_rms_deg},
          {"carrying_err_deg", carrying_err_deg},
          {"carrying_std_deg", carrying_std_deg},
          {"signs_ok", signs_ok ? 1.0 : 0.0},
          {"converged", converged ? 1.0 : 0.0},
          {"identifiable", identifiable ? 1.0 : 0.0},
          {"hinge", hinge ? 1.0 : 0.0},
          {"iterations", double(iterations)},
          {"solve_ms", solve_ms},
          {"online_convergence_s", online_convergence_s},
          {"online_us_per_sample", online_us_per_sample}};
}

TrialMetrics ComputeMetrics(const Truth& truth, const PipelineResult& r) {
  TrialMetrics m;
  const CalibrationResult& c = r.calibration;
  m.converged = c.converged;
  m.identifiable = c.identifiable;
  m.hinge = r.joint_model == JointModel::kHinge;
  m.iterations = c.iterations;
  m.solve_ms = c.solve_ms;
  m.axis1_err_deg = AngleBetweenAxes(c.j1_S1, truth.j1_S1, true) * kRadToDeg;
  m.axis2_err_deg = AngleBetweenAxes(c.j2_S2, truth.j2_S2, true) * kRadToDeg;
  // a hinge answer is the FE hinge (its axis in S1 is j1) or the PS hinge (its axis in S2 is
  // j2), whichever it is nearer: its axis and angle are compared with that one's
  const bool ps_hinge = m.hinge && m.axis2_err_deg < m.axis1_err_deg;
  if (ps_hinge) m.axis1_err_deg = m.axis2_err_deg;
  m.signs_ok = m.hinge ? ps_hinge ? c.j2_S2.dot(truth.j2_S2) > 0 : c.j1_S1.dot(truth.j1_S1) > 0
                       : c.j1_S1.dot(truth.j1_S1) > 0 && c.j2_S2.dot(truth.j2_S2) > 0;
  const size_t n = truth.t_s.size();
  if (r.angles.fe_deg.size() != n || r.heading.delta_rad.size() != n) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    m.delta_rms_deg = m.delta_max_deg = nan;
    m.fe_offset_deg = m.fe_std_deg = m.fe_rms_deg = nan;
    m.ps_offset_deg = m.ps_std_deg = m.ps_rms_deg = nan;
    m.carrying_err_deg = m.carrying_std_deg = nan;
    if (m.hinge) m.axis2_err_deg = nan;
    return m;
  }
  // a hinge's sign is arbitrary without reference angles (its axes' sign, signs_ok): its angle
  // is judged at the truth's sign there
  const double sign = m.hinge && !r.angles.zeroed_from_reference && !m.signs_ok ? -1.0 : 1.0;
  std::vector<double> dd(n), fe(n), ps(n);
  for (size_t k = 0; k < n; ++k) {
    dd[k] = Wrap180(r.heading.delta_rad[k] * kRadToDeg - truth.delta_deg[k]);
    fe[k] = Wrap180(sign * r.angles.fe_deg[k] - (ps_hinge ? truth.ps_deg[k] : truth.fe_deg[k]));
    ps[k] = Wrap180(r.angles.ps_deg[k] - truth.ps_deg[k]);
  }
  const Summary sd = Summarize(dd), sf = Summarize(fe), sp = Summarize(ps);
  const Summary sc = Summarize(r.angles.carrying_deg);
  m.delta_rms_deg = sd.rms;
  m.delta_max_deg = sd.max_abs;
  m.fe_offset_deg = sf.mean;
  m.fe_std_deg = sf.std;
  m.fe_rms_deg = sf.rms;
  m.ps_offset_deg = sp.mean;
  m.ps_std_deg = sp.std;
  m.ps_rms_deg = sp.rms;
  m.carrying_err_deg = sc.mean - truth.carrying_angle_deg;
  m.carrying_std_deg = sc.std;
  if (m.hinge) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    m.axis2_err_deg = nan;
    m.ps_offset_deg = m.ps_std_deg = m.ps_rms_deg = nan;
    m.carrying_err_deg = m.carrying_std_deg = nan;
  }
  return m;
}

}  // namespace elbowcal
