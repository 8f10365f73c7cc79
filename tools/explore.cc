// scratch: accuracy over seeds (not built by default)
#include <cstdio>
#include <cstdlib>
#include "runner/metrics.h"
#include "common/rotation.h"
using namespace elbowcal;
int main(int argc, char** argv) {
  int n = argc > 1 ? atoi(argv[1]) : 20;
  std::string kind = argc > 2 ? argv[2] : "pick_and_place";
  std::string solver = argc > 3 ? argv[3] : "gn";
  int nlin = 0, bad = 0, unid = 0, signs_ok = 0;
  double dsum = 0, csum = 0, ms = 0, worst1 = 0, worst2 = 0;
  for (int s = 1; s <= n; ++s) {
    Scenario sc = DefaultScenario();
    sc.seed = s;
    sc.motion.kind = kind;
    if (getenv("NOBIAS")) { sc.sensors.gyro.bias_rad_s = 0; sc.sensors.gyro.bias_walk_rad_s2_sqrthz = 0; }
    if (getenv("NONOISE")) sc.sensors.gyro.noise_density_rad_s_sqrthz = 0;
    if (getenv("NOINCL")) sc.sensors.orientation.inclination_deg = 0;
    if (getenv("INCL")) sc.sensors.orientation.inclination_deg = atof(getenv("INCL"));
    if (getenv("TAU")) sc.sensors.orientation.correlation_s = atof(getenv("TAU"));
    if (getenv("NOHEAD")) sc.heading.preset = "";
    Simulation sim = Simulate(sc);
    (void)0;
    PipelineParams pp;
    pp.calibration.solver = solver;
    if (getenv("W")) pp.tracking.window_s = atof(getenv("W"));
    if (getenv("STEP")) pp.tracking.step_s = atof(getenv("STEP"));
    if (getenv("FRESH")) pp.calibration.scan_fresh_every = atoi(getenv("FRESH"));
    if (getenv("CONT")) pp.calibration.scan_als_continued_iterations = atoi(getenv("CONT"));
    if (getenv("ALS")) pp.calibration.scan_als_iterations = atoi(getenv("ALS"));
    if (getenv("HM")) pp.heading_model = getenv("HM");
    if (getenv("LAMBDA")) pp.flexible.smoothness = atof(getenv("LAMBDA"));
    if (getenv("KNOTS")) pp.spline_knot_spacing_s = atof(getenv("KNOTS"));
    if (getenv("EVID")) pp.strong_evidence_bic = atof(getenv("EVID"));
    if (getenv("PKNOTS")) pp.pwl_knot_spacing_s = atof(getenv("PKNOTS"));
    if (getenv("PRIOR")) pp.tracking.prior_rad_s = atof(getenv("PRIOR"));
    if (getenv("SINE")) { sc.heading.preset = ""; sc.heading.s2.kind = "sinusoid"; sc.heading.s2.amplitude_deg = 80; sc.heading.s2.period_s = atof(getenv("SINE")); sim = Simulate(sc); }
    if (getenv("DUR")) { sc.motion.duration_s = atof(getenv("DUR")); sim = Simulate(sc); }
    if (getenv("NOREF")) pp.use_reference = false;
    PipelineResult r = RunPipeline(sim.recording, pp);
    if (r.calibration.j1_S1.dot(sim.truth.j1_S1) > 0 && r.calibration.j2_S2.dot(sim.truth.j2_S2) > 0) signs_ok++;
    TrialMetrics m = ComputeMetrics(sim.truth, r);
    ms += m.solve_ms;
    if (getenv("TRUEAX")) {
      r.heading = TrackHeading(sim.recording, sim.truth.j1_S1, sim.truth.j2_S2, 0, sim.truth.delta_deg[0]*kDegToRad, 0, pp.tracking);
      m = ComputeMetrics(sim.truth, r);
      m.axis1_err_deg = m.axis2_err_deg = 0;
    }
    if (getenv("LINEAR")) {
      for (size_t k = 0; k < r.heading.delta_rad.size(); ++k) r.heading.delta_rad[k] = r.calibration.Delta(sim.recording.t_s[k]);
      r.angles = ComputeJointAngles(sim.recording, r.calibration.j1_S1, r.calibration.j2_S2, r.heading.delta_rad, true, 0);
      m = ComputeMetrics(sim.truth, r);
    }
    if (r.heading_model == "linear") nlin++;
    if (getenv("SHOWHM")) printf("seed %d model %s\n", s, r.heading_model.c_str());
    dsum += m.delta_rms_deg; csum += m.carrying_std_deg;
    worst1 = std::max(worst1, m.axis1_err_deg);
    worst2 = std::max(worst2, m.axis2_err_deg);
    if (!r.calibration.identifiable) unid++;
    if (getenv("QUIET")) {} else if (m.axis1_err_deg > 2 || m.axis2_err_deg > 2 || n <= 20)
      printf("seed %d: ax %.2f %.2f delta %.2f fe %.2f/%.2f ps %.2f/%.2f car %.2f/%.2f it %d conv %d id %d %s sv %.2e [%s]\n", s,
             m.axis1_err_deg, m.axis2_err_deg, m.delta_rms_deg, m.fe_offset_deg, m.fe_std_deg,
             m.ps_offset_deg, m.ps_std_deg, m.carrying_err_deg, m.carrying_std_deg, m.iterations,
             m.converged, m.identifiable, r.calibration.reason.c_str(), r.calibration.singular_values[5]/r.calibration.singular_values[0], r.signs.how.c_str());
    if (m.axis1_err_deg > 2 || m.axis2_err_deg > 2) {
      bad++;
      ConstraintData d = PrepareConstraintData(sim.recording);
      LinearHeadingParams tp;
      tp.j1 = SphericalAxis::FromVector(sim.truth.j1_S1);
      tp.j2 = SphericalAxis::FromVector(sim.truth.j2_S2);
      double dur = sim.truth.t_s.back();
      tp.a_rad_s = (sim.truth.delta_deg.back() - sim.truth.delta_deg.front()) / dur * kDegToRad;
      tp.b_rad = 0.5 * (sim.truth.delta_deg.back() + sim.truth.delta_deg.front()) * kDegToRad;
      double ct = EvaluateNormalEquations(d, tp, nullptr, nullptr);
      LocalSolution ls = SolveGaussNewton(d, tp, pp.calibration);
      auto starts = GlobalStarts(d, pp.calibration);
      printf("   cost found %.5g, cost at truth %.5g, GN from truth %.5g; starts:", r.calibration.cost, ct, ls.cost);
      for (auto& st : starts) printf(" b=%.0f", st.b_rad * kRadToDeg);
      printf(" truth b=%.0f\n", tp.b_rad * kRadToDeg);
    }
  }
  printf("signs right %d / %d, linear chosen %d\n", signs_ok, n, nlin);
  printf("mean delta rms %.3f, mean carrying std %.3f\n", dsum / n, csum / n);
  printf("bad %d / %d, unidentifiable %d, mean solve %.2f ms, worst %.2f %.2f\n", bad, n, unid, ms / n, worst1, worst2);
}
