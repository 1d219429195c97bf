// The `--method surrogate` section of report.md and summary.json
// (surrogate_method.h): yield, tails, the surrogate's error and its effect on
// the yield, the real-sample check and the JCGM 101 adaptive procedure on the
// surrogate with its GUM validation.
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "montecarlo/counter_rng.h"
#include "montecarlo/jcgm101.h"
#include "montecarlo/results.h"
#include "montecarlo/sample.h"
#include "montecarlo/surrogate_method.h"

namespace seedsim::montecarlo {

namespace {

std::string F(double v, const char* fmt) {
  if (std::isnan(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
double Get(const nlohmann::json& j, const char* k) { return j.contains(k) && j.at(k).is_number() ? j.at(k).get<double>() : NAN; }

struct CheckTally {
  int n = 0, agree = 0, predicted_fail = 0, predicted_fail_real_fail = 0;
  double ss = 0;  // (real − predicted worst)²
  nlohmann::json rows = nlohmann::json::array();
};

// JCGM 101 §7.9 on the surrogate of the GUM point, with the GUM's Type A
// sensor-noise term added as a normal deviate (every real sample has its own
// noise; the surrogate is the noise-free response).
nlohmann::json Jcgm101OnSurrogate(const MonteCarloPlan& plan, const SurrogateStudy& study, const SurrogateModeStudy& ms,
                                  const nlohmann::json& gum_mode, std::string* line) {
  const auto vidx = ValidationPointIndices(plan);
  std::size_t gv = 0;
  for (std::size_t v = 0; v < vidx.size(); ++v)
    if (vidx[v] == plan.gum_point) gv = v;
  const double u_a = gum_mode.is_object() && gum_mode.contains("type_a") ? Get(gum_mode.at("type_a"), "u_pct") : 0.0;
  const Surrogate& s = ms.points.at(gv);
  const std::uint64_t noise_id = NameId("surrogate jcgm101 noise");
  const std::uint64_t jseed = SplitMix64(study.draw_seed ^ NameId("jcgm101"));
  const SurrogateDrawer drawer(plan, jseed);
  auto model = [&](std::uint64_t i) {
    const double noise = std::isfinite(u_a) && u_a > 0 ? u_a * NormalQuantile(CounterUniform(jseed, i, noise_id)) : 0.0;
    thread_local std::vector<double> x;
    drawer.Draw(i, &x);
    return s.Predict(x) + noise;
  };
  AdaptiveOptions o;
  o.threads = study.options.threads;
  const AdaptiveResult r = RunAdaptiveMonteCarlo(model, o);
  const double y = Get(gum_mode, "y_pct"), u = Get(gum_mode, "u_c_pct"), U = Get(gum_mode, "U95_pct");
  GumValidation v;
  if (gum_mode.is_object() && !gum_mode.empty()) {
    v = ValidateGum(y, u, U, r, o.ndig);
  } else {
    v.verdict = "inconclusive";
    v.why = "no GUM budget in this result (montecarlo.gum = false, or its runs are not complete)";
  }
  nlohmann::json j = {{"point", plan.gum_point},          {"ndig", o.ndig},
                      {"batch", o.batch},                 {"batches", r.batches},
                      {"draws", r.draws},                 {"converged", r.converged},
                      {"y_pct", Num(r.y)},                {"u_pct", Num(r.u)},
                      {"low_pct", Num(r.low)},            {"high_pct", Num(r.high)},
                      {"delta_pct", Num(r.delta)},        {"s_y_pct", Num(r.s_y)},
                      {"s_u_pct", Num(r.s_u)},            {"s_low_pct", Num(r.s_low)},
                      {"s_high_pct", Num(r.s_high)},      {"type_a_noise_pct", Num(u_a)},
                      {"gum_y_pct", Num(y)},              {"gum_u_pct", Num(u)},
                      {"gum_U95_pct", Num(U)},            {"delta_val_pct", Num(v.delta)},
                      {"d_low_pct", Num(v.d_low)},        {"d_high_pct", Num(v.d_high)},
                      {"verdict", v.verdict},             {"why", v.why},
                      {"borderline", v.borderline},
                      {"surrogate_error_pct", Num(ms.error)}};
  std::ostringstream l;
  l << "JCGM 101 adaptive procedure (§7.9) on the surrogate of p" << plan.gum_point << "'s signed error"
    << (u_a > 0 ? " plus the GUM's Type A sensor-noise term (" + F(u_a, "%.3g") + " %)" : std::string()) << ": " << r.batches
    << " batches of " << o.batch << " (" << r.draws << " draws), " << (r.converged ? "converged" : "**not converged**")
    << " (delta = " << F(r.delta, "%.2g") << " % from u(y) to " << o.ndig << " significant digits; 2 s of y, u, ends: "
    << F(2 * r.s_y, "%.2g") << ", " << F(2 * r.s_u, "%.2g") << ", " << F(2 * r.s_low, "%.2g") << ", " << F(2 * r.s_high, "%.2g")
    << " %): y = " << F(r.y, "%.4g") << " %, u(y) = " << F(r.u, "%.3g") << " %, 95 % interval [" << F(r.low, "%.4g") << ", "
    << F(r.high, "%.4g") << "] %. GUM validation (§8): ";
  if (gum_mode.is_object() && !gum_mode.empty())
    l << "GUM [" << F(y - U, "%.4g") << ", " << F(y + U, "%.4g") << "] %, d_low = " << F(v.d_low, "%.3g") << " %, d_high = "
      << F(v.d_high, "%.3g") << " %, delta_val = " << F(v.delta, "%.2g") << " % -> **" << v.verdict << "**";
  else
    l << "**" << v.verdict << "**";
  if (!v.why.empty()) l << " (" << v.why << ")";
  if (v.borderline) l << " (borderline: a d within 2 s of its Monte Carlo end of delta_val; one more digit would settle it)";
  if (std::isfinite(v.delta))
    l << ". The surrogate's own error (" << F(ms.error, "%.3g") << " % RMS at a point) is "
      << (ms.error > v.delta ? "larger than delta_val: to that extent the verdict is about the surrogate, not the instrument"
                             : "within delta_val");
  l << ".";
  *line = l.str();
  return j;
}

}  // namespace

std::string SurrogateMethodSection(const MonteCarloPlan& plan, const SurrogateStudy& study, const std::vector<SampleRecord>& checks,
                                   const nlohmann::json& gum_j, nlohmann::json* out) {
  *out = nlohmann::json::object();
  std::ostringstream md;
  md << "## Surrogate method (`--method surrogate`)\n\n";
  if (!study.available) {
    md << "No surrogate: " << study.why << ".\n\n";
    for (const std::string& m : plan.modes) (*out)[m] = {{"method", "surrogate"}, {"available", false}, {"why", study.why}};
    return md.str();
  }
  md << "Design of experiments: the " << study.design << " direct samples above (the run's `--samples`, drawn with its sampling); "
     << study.holdout << " of them (index mod 10 = 9) held out, a quadratic response surface per validation point fitted to the "
     << study.training << " others. Then " << study.options.draws << " instruments drawn on the surrogates (plain Monte Carlo, "
     << "their own seed). The surrogate's error e is the larger of its leave-one-out and hold-out RMS at a point; the yield "
     << "band moves the spec by -/+ 2e. The direct yield of the design stays the reference.\n\n"
     << "| mode | yield on surrogate | 95 % interval (Wilson, draws) | yield, spec -/+ 2e | e | LOO RMS (max) | hold-out RMS / max | "
        "hold-out pass/fail agree | p50 | p95 | p99 |\n|---|---:|---|---|---:|---:|---|---:|---:|---:|---:|\n";
  std::map<std::int64_t, const SampleRecord*> by_draw;
  for (const auto& c : checks) by_draw[c.index] = &c;
  std::ostringstream after;
  for (const SurrogateModeStudy& ms : study.modes) {
    const double y = double(ms.passed) / double(ms.draws);
    const WilsonInterval wi = Wilson(ms.passed, ms.draws);
    const double ys = double(ms.passed_sure) / double(ms.draws), ym = double(ms.passed_maybe) / double(ms.draws);
    md << "| " << ms.mode << " | " << F(100 * y, "%.2f") << " % | [" << F(100 * wi.lo, "%.2f") << ", " << F(100 * wi.hi, "%.2f")
       << "] % | " << F(100 * ys, "%.2f") << "-" << F(100 * ym, "%.2f") << " % | " << F(ms.error, "%.3g") << " % | "
       << F(ms.max_rms_loo, "%.3g") << " % | " << F(ms.holdout_rms, "%.3g") << " / " << F(ms.holdout_max, "%.3g") << " % | "
       << ms.holdout_passfail_agree << " of " << ms.holdout_n << " | " << F(ms.p50, "%.3g") << " % | " << F(ms.p95, "%.3g")
       << " % | " << F(ms.p99, "%.3g") << " % |\n";
    nlohmann::json j = {{"method", "surrogate"},
                        {"available", true},
                        {"design_samples", study.design},
                        {"training_samples", study.training},
                        {"holdout_samples", study.holdout},
                        {"holdout_rule", "sample index mod 10 = 9 (none below 20 samples)"},
                        {"draws", ms.draws},
                        {"draw_seed", study.draw_seed},
                        {"yield_pct", 100 * y},
                        {"yield_ci95_pct", {100 * wi.lo, 100 * wi.hi}},
                        {"surrogate_error_pct", Num(ms.error)},
                        {"yield_spec_shifted_pct", {100 * ys, 100 * ym}},
                        {"max_rms_loo_pct", Num(ms.max_rms_loo)},
                        {"min_q2", Num(ms.min_q2)},
                        {"holdout_rms_pct", Num(ms.holdout_rms)},
                        {"holdout_max_pct", Num(ms.holdout_max)},
                        {"holdout_worst_rms_pct", Num(ms.holdout_worst_rms)},
                        {"holdout_passfail_agree", ms.holdout_passfail_agree},
                        {"holdout_evaluated", ms.holdout_n},
                        {"error_p50_pct", Num(ms.p50)},
                        {"error_p95_pct", Num(ms.p95)},
                        {"error_p99_pct", Num(ms.p99)},
                        {"error_max_pct", Num(ms.max)},
                        {"draw_wall_s", study.draw_wall_s}};
    // Real-sample check of the draws the surrogates call failing or marginal.
    CheckTally t;
    SurrogateSet set(ms.points);
    std::vector<double> z, yv;
    for (std::uint64_t d : study.check_draws) {
      const auto it = by_draw.find(std::int64_t(d));
      if (it == by_draw.end() || it->second->status != "ok") continue;
      const SampleRecord& r = *it->second;
      const double pw = set.Worst(r.values, &z, &yv);
      const double rw = ms.mode == "nominal" ? r.worst_nominal_pct : r.worst_factory_pct;
      if (std::isnan(rw)) continue;
      const bool pf = pw > plan.spec_pct, rf = rw > plan.spec_pct;
      ++t.n;
      t.agree += pf == rf;
      t.predicted_fail += pf;
      t.predicted_fail_real_fail += pf && rf;
      t.ss += (rw - pw) * (rw - pw);
      t.rows.push_back({{"draw", d}, {"predicted_worst_pct", pw}, {"real_worst_pct", rw}});
    }
    std::size_t stored = 0, failed = 0;
    for (std::uint64_t d : study.check_draws)
      if (by_draw.count(std::int64_t(d))) ++stored, failed += by_draw.at(std::int64_t(d))->status != "ok";
    j["checks"] = {{"selected", study.check_draws.size()}, {"simulated", stored}, {"failed_simulations", failed},
                   {"evaluated", t.n}, {"passfail_agree", t.agree}, {"predicted_fail", t.predicted_fail},
                   {"predicted_fail_real_fail", t.predicted_fail_real_fail},
                   {"worst_rms_diff_pct", t.n ? Num(std::sqrt(t.ss / t.n)) : Num(NAN)}, {"rows", t.rows}};
    after << "Mode " << ms.mode << ", real-sample check: " << study.check_draws.size()
          << " draws chosen over all modes (per mode the first the surrogates call failing and the first they put within 2e "
             "under the spec), "
          << stored << " simulated" << (failed ? " (" + std::to_string(failed) + " simulations failed)" : std::string()) << ": "
          << "pass/fail as predicted for " << t.agree << " of " << t.n << "; " << t.predicted_fail_real_fail << " of "
          << t.predicted_fail << " predicted failures really fail; RMS of real - predicted worst error "
          << (t.n ? F(std::sqrt(t.ss / t.n), "%.3g") : std::string("n/a")) << " %.\n\n";
    const nlohmann::json gm = gum_j.is_object() && gum_j.contains(ms.mode) ? gum_j.at(ms.mode) : nlohmann::json::object();
    std::string line;
    j["jcgm101"] = Jcgm101OnSurrogate(plan, study, ms, gm, &line);
    after << "Mode " << ms.mode << ": " << line << "\n\n";
    (*out)[ms.mode] = j;
  }
  md << "\n" << after.str();
  return md.str();
}

}  // namespace seedsim::montecarlo
