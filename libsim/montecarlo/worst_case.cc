#include "montecarlo/worst_case.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "montecarlo/counter_rng.h"
#include "montecarlo/fd_io.h"
#include "montecarlo/sample.h"
#include "montecarlo/store.h"
#include "montecarlo/surrogate.h"
#include "pipeline/pipeline.h"

namespace seedsim::montecarlo {

namespace fs = std::filesystem;

namespace {

constexpr double kZ95 = 1.959963984540054;
constexpr double kGroupZCap = 3.0;  // a group's or a grouped input's own factor, in standard normal units

std::string G(double v, const char* fmt) {
  if (std::isnan(v)) return "nan";
  char b[48];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

double Clamp1(double t) { return std::clamp(std::isfinite(t) ? t : 0.0, -1.0, 1.0); }

double ModeError(const SampleRecord& r, const std::string& mode, std::size_t v) {
  const auto& e = mode == "nominal" ? r.err_nominal_pct : r.err_factory_pct;
  return v < e.size() ? e[v] : NAN;
}
double ModeWorst(const SampleRecord& r, const std::string& mode) {
  return mode == "nominal" ? r.worst_nominal_pct : r.worst_factory_pct;
}

}  // namespace

std::vector<CornerVariable> CornerVariables(const MonteCarloPlan& plan) {
  std::vector<CornerVariable> v;
  for (const auto& [name, dev] : plan.lots) v.push_back({CornerVariable::Kind::kLot, "lot " + name, name, 0});
  for (const auto& [name, rho] : plan.groups) v.push_back({CornerVariable::Kind::kGroup, "group " + name, name, 0});
  for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
    v.push_back({CornerVariable::Kind::kInstance, plan.tolerances[i].target, plan.tolerances[i].target, i});
  return v;
}

std::vector<double> CornerInputs(const MonteCarloPlan& plan, const std::vector<double>& t) {
  const std::size_t m = plan.lots.size() + plan.groups.size() + plan.tolerances.size();
  if (t.size() != m)
    throw std::invalid_argument("CornerInputs: " + std::to_string(t.size()) + " corner variables, the plan has " + std::to_string(m));
  std::size_t k = 0;
  std::map<std::string, double> lot_d, group_z;
  for (const auto& [name, dev] : plan.lots) lot_d[name] = Clamp1(t[k++]) * dev.Limit();
  for (const auto& [name, rho] : plan.groups) group_z[name] = kGroupZCap * Clamp1(t[k++]);
  std::vector<double> x;
  x.reserve(plan.tolerances.size());
  for (const Tolerance& tol : plan.tolerances) {
    const double ti = Clamp1(t[k++]);
    const double lim = tol.instance.Limit();
    double d;
    if (tol.group.empty()) {
      d = ti * lim;
    } else {
      // As DrawSample: the group's factor and the input's own, through its distribution.
      const double rho = plan.groups.at(tol.group);
      const double z = std::sqrt(rho) * group_z.at(tol.group) + std::sqrt(1 - rho) * kGroupZCap * ti;
      const double u = std::clamp(NormalCdf(z), 1e-16, 1 - 1e-16);
      d = std::clamp(tol.instance.FromUniform(u), -lim, lim);
    }
    if (!tol.lot.empty()) d += lot_d.at(tol.lot);
    x.push_back(tol.relative ? tol.nominal * (1.0 + d) : tol.nominal + d);
  }
  return x;
}

Corner MaximiseOverBox(const MonteCarloPlan& plan, const std::function<double(const std::vector<double>&)>& f,
                       const CornerOptions& options) {
  const std::size_t m = CornerVariables(plan).size();
  auto F = [&](const std::vector<double>& t) {
    const double y = f(CornerInputs(plan, t));
    return std::isfinite(y) ? y : -INFINITY;
  };
  // The gradient's signs at the centre: the linear model's optimum.
  std::vector<double> t(m, 0.0), grad(m, 0.0);
  for (std::size_t k = 0; k < m; ++k) {
    std::vector<double> a = t, b = t;
    a[k] = 0.5;
    b[k] = -0.5;
    grad[k] = F(a) - F(b);
  }
  // (A variable without a gradient starts at +1: it may act through
  // quadratic or interaction terms only; refinement moves it.)
  std::vector<double> s(m, 0.0);
  for (std::size_t k = 0; k < m; ++k) s[k] = grad[k] < 0 ? -1.0 : 1.0;
  // Sign patterns of the variables that matter most.
  std::vector<std::size_t> order(m);
  for (std::size_t k = 0; k < m; ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::fabs(grad[a]) > std::fabs(grad[b]); });
  const std::size_t top = std::min<std::size_t>({order.size(), options.enumerate_top, 20});
  std::vector<double> best = s;
  double best_f = F(best);
  for (std::uint64_t mask = 1; mask < (std::uint64_t(1) << top); ++mask) {
    std::vector<double> c = s;
    for (std::size_t j = 0; j < top; ++j)
      if ((mask >> j) & 1) c[order[j]] = -s[order[j]];
    const double fc = F(c);
    if (fc > best_f) {
      best_f = fc;
      best = std::move(c);
    }
  }
  // Coordinate refinement: per variable the best of both ends and of the
  // parabola's stationary point (exact for a quadratic model).
  for (int sweep = 0; sweep < options.refine_sweeps; ++sweep) {
    bool improved = false;
    for (std::size_t k = 0; k < m; ++k) {
      std::vector<double> c = best;
      auto at = [&](double v) {
        c[k] = v;
        return F(c);
      };
      const double fm = at(-1.0), f0 = at(0.0), fp = at(1.0);
      std::vector<std::pair<double, double>> cand = {{-1.0, fm}, {0.0, f0}, {1.0, fp}};
      const double a = (fp + fm - 2 * f0) / 2, b = (fp - fm) / 2;
      if (std::isfinite(a) && std::isfinite(b) && a < 0) {
        const double ts = -b / (2 * a);
        if (ts > -1 && ts < 1) cand.push_back({ts, at(ts)});
      }
      for (const auto& [v, fv] : cand)
        if (fv > best_f + 1e-12 * (1 + std::fabs(best_f))) {
          best_f = fv;
          best[k] = v;
          improved = true;
        }
    }
    if (!improved) break;
  }
  // Variables the objective does not need away from nominal go back to it.
  for (std::size_t k = 0; k < m; ++k) {
    if (best[k] == 0.0) continue;
    std::vector<double> c = best;
    c[k] = 0.0;
    const double fc = F(c);
    if (fc >= best_f - 1e-12 * (1 + std::fabs(best_f))) {  // (rounding aside)
      best_f = fc;
      best = std::move(c);
    }
  }
  Corner out;
  out.t = best;
  out.values = CornerInputs(plan, best);
  out.objective = best_f;
  return out;
}

WorstCaseAnalysis FindWorstCases(const MonteCarloPlan& plan, const std::vector<SampleRecord>& samples,
                                 const WorstCaseOptions& options) {
  WorstCaseAnalysis a;
  const std::size_t p = plan.tolerances.size();
  const auto vidx = ValidationPointIndices(plan);
  std::vector<const SampleRecord*> ok;
  for (const auto& r : samples)
    if (r.status == "ok" && r.values.size() == p) ok.push_back(&r);
  if (ok.size() < 2 * p + 2) {
    a.why = "the search runs on quadratic surrogates of the samples, which need at least 2 x inputs + 2 = " +
            std::to_string(2 * p + 2) + " good samples (have " + std::to_string(ok.size()) + ")";
    return a;
  }
  for (const std::string& mode : plan.modes) {
    const std::size_t first = a.candidates.size();
    for (std::size_t v = 0; v < vidx.size(); ++v) {
      std::vector<std::vector<double>> X;
      std::vector<double> y;
      for (const SampleRecord* r : ok) {
        const double e = ModeError(*r, mode, v);
        if (!std::isfinite(e)) continue;
        X.push_back(r->values);
        y.push_back(e);
      }
      Surrogate s;
      try {
        s = FitSurrogate(X, y);
      } catch (const std::invalid_argument&) {
        continue;  // too few finite errors at this point
      }
      WorstCaseCandidate c;
      c.mode = mode;
      c.validation = v;
      c.point = vidx[v];
      c.surrogate_rms_loo_pct = s.rms_loo;
      bool have = false;
      for (double sign : {1.0, -1.0}) {
        Corner k = MaximiseOverBox(plan, [&](const std::vector<double>& x) { return sign * s.Predict(x); }, options.search);
        if (!have || k.objective > c.corner.objective) {
          c.corner = std::move(k);
          have = true;
        }
      }
      c.predicted_pct = s.Predict(c.corner.values);
      // The causes: how much of the predicted error each variable carries
      // (the change when it alone goes back to nominal).
      for (std::size_t k = 0; k < c.corner.t.size(); ++k) {
        if (c.corner.t[k] == 0.0) continue;
        std::vector<double> t0 = c.corner.t;
        t0[k] = 0.0;
        c.causes.push_back({k, c.predicted_pct - s.Predict(CornerInputs(plan, t0))});
      }
      std::stable_sort(c.causes.begin(), c.causes.end(),
                       [](const auto& x, const auto& y) { return std::fabs(x.second) > std::fabs(y.second); });
      a.candidates.push_back(std::move(c));
    }
    // The distinct corners of this mode with the largest predicted |error|.
    std::vector<std::size_t> idx;
    for (std::size_t i = first; i < a.candidates.size(); ++i) idx.push_back(i);
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t x, std::size_t y) {
      return std::fabs(a.candidates[x].predicted_pct) > std::fabs(a.candidates[y].predicted_pct);
    });
    std::size_t taken = 0;
    for (std::size_t i : idx) {
      if (taken >= options.simulate_per_mode) break;
      bool dup = false;
      for (std::size_t j : a.to_simulate)
        dup = dup || (a.candidates[j].mode == mode && a.candidates[j].corner.t == a.candidates[i].corner.t);
      if (dup) continue;
      a.to_simulate.push_back(i);
      ++taken;
    }
  }
  a.supported = !a.candidates.empty();
  if (!a.supported) a.why = "no validation point had enough finite errors for a surrogate";
  return a;
}

void SimulateWorstCases(const MonteCarloPlan& plan, WorstCaseAnalysis& analysis, const InstrumentSimulator& simulate) {
  if (!simulate || analysis.to_simulate.empty()) return;
  // One simulation per distinct corner (a corner may be the worst of both modes).
  std::vector<std::vector<double>> list;
  std::vector<std::size_t> which;
  for (std::size_t i : analysis.to_simulate) {
    const auto& v = analysis.candidates[i].corner.values;
    const auto it = std::find(list.begin(), list.end(), v);
    which.push_back(std::size_t(it - list.begin()));
    if (it == list.end()) list.push_back(v);
  }
  const std::vector<SampleRecord> recs = simulate(list);
  for (std::size_t k = 0; k < analysis.to_simulate.size(); ++k) {
    WorstCaseCandidate& c = analysis.candidates[analysis.to_simulate[k]];
    c.simulated = true;
    if (which[k] >= recs.size()) {
      c.status = "failed";
      c.reason = "no record from the simulator";
      continue;
    }
    const SampleRecord& r = recs[which[k]];
    c.status = r.status;
    c.reason = r.reason;
    if (r.status != "ok") continue;
    c.simulated_pct = ModeError(r, c.mode, c.validation);
    c.simulated_worst_pct = ModeWorst(r, c.mode);
    c.within_spec = std::isfinite(c.simulated_worst_pct) && c.simulated_worst_pct <= plan.spec_pct;
  }
}

InstrumentSimulator SimulateInForkedWorkers(const MonteCarloPlan& plan, std::uint64_t seed, std::string cache_dir, int jobs) {
  return [&plan, seed, cache_dir, jobs](const std::vector<std::vector<double>>& list) {
    const std::size_t n = list.size();
    std::vector<SampleRecord> out(n);
    for (std::size_t i = 0; i < n; ++i) {
      out[i].index = std::int64_t(i);
      out[i].status = "failed";
      out[i].reason = "worker process died";
      out[i].values = list[i];
    }
    const std::size_t J = std::min<std::size_t>(n, std::size_t(std::max(1, jobs)));
    std::vector<std::pair<pid_t, int>> kids;
    std::fflush(nullptr);
    for (std::size_t j = 0; j < J; ++j) {
      int p[2];
      if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error("pipe failed");
      const pid_t pid = ::fork();
      if (pid < 0) throw std::runtime_error("fork failed");
      if (pid == 0) {
        ::prctl(PR_SET_PDEATHSIG, SIGKILL);
        ::close(p[0]);
        for (const auto& [other_pid, fd] : kids) ::close(fd);
        std::unique_ptr<Evaluator> ev;
        for (std::size_t i = j; i < n; i += J) {
          SampleRecord rec;
          try {
            if (const std::string why = NonPhysicalDraw(plan, list[i]); !why.empty()) {
              rec.status = "failed";
              rec.reason = why;
              rec.values = list[i];
            } else {
              if (!ev) ev = std::make_unique<Evaluator>(plan, Evaluator::Options{cache_dir});
              rec = ev->Evaluate(list[i], seed, kWorstCaseNoiseIndex);
            }
          } catch (const std::exception& e) {
            rec = SampleRecord{};
            rec.status = "failed";
            rec.reason = std::string("simulation: ") + e.what();
            rec.values = list[i];
          }
          rec.index = std::int64_t(i);
          const std::string line = SerializeRecord(rec);
          const std::uint64_t len = line.size();
          if (!WriteAll(p[1], &len, sizeof len) || !WriteAll(p[1], line.data(), line.size())) ::_exit(0);
        }
        ::_exit(0);
      }
      ::close(p[1]);
      kids.push_back({pid, p[0]});
    }
    for (const auto& [pid, fd] : kids) {
      while (true) {
        std::uint64_t len = 0;
        if (!ReadAll(fd, &len, sizeof len) || len >= (1u << 30)) break;
        std::string line(len, '\0');
        if (!ReadAll(fd, line.data(), len)) break;
        SampleRecord r = DeserializeRecord(line);
        if (r.index >= 0 && std::size_t(r.index) < n) out[std::size_t(r.index)] = std::move(r);
      }
      ::close(fd);
      int status = 0;
      ::waitpid(pid, &status, 0);
    }
    return out;
  };
}

// ---- yield against spec ----

double WilsonWidthPct(std::uint64_t passed, std::uint64_t n) {
  if (n == 0) return 100.0;
  const WilsonInterval w = Wilson(passed, n);
  return 100.0 * (w.hi - w.lo);
}

std::uint64_t SamplesForWidth(double yield, double width_pct) {
  if (!(width_pct > 0) || !std::isfinite(yield)) return 0;
  const double y = std::clamp(yield, 0.0, 1.0), z2 = kZ95 * kZ95;
  auto width = [&](double n) { return 100.0 * 2 * kZ95 * std::sqrt(y * (1 - y) / n + z2 / (4 * n * n)) / (1 + z2 / n); };
  std::uint64_t lo = 1, hi = 1;
  while (width(double(hi)) > width_pct && hi < (std::uint64_t(1) << 50)) hi *= 2;
  while (lo < hi) {
    const std::uint64_t mid = lo + (hi - lo) / 2;
    if (width(double(mid)) <= width_pct) hi = mid;
    else lo = mid + 1;
  }
  return lo;
}

std::vector<bool> PassesByMode(const MonteCarloPlan& plan, const SampleRecord& r) {
  std::vector<bool> out;
  for (const std::string& m : plan.modes) {
    const double w = ModeWorst(r, m);
    out.push_back(r.status == "ok" && std::isfinite(w) && w <= plan.spec_pct);
  }
  return out;
}

bool CiWidthReached(const std::vector<std::uint64_t>& passed, std::uint64_t n, double width_pct) {
  if (n == 0 || passed.empty()) return false;
  for (std::uint64_t k : passed)
    if (!(WilsonWidthPct(k, n) <= width_pct)) return false;
  return true;
}

std::vector<YieldAtSpec> YieldVsSpecTable(const MonteCarloPlan& plan, const std::vector<SampleRecord>& samples) {
  std::vector<YieldAtSpec> out;
  for (const std::string& m : plan.modes) {
    std::vector<double> w;
    for (const auto& r : samples)
      if (r.status == "ok" && std::isfinite(ModeWorst(r, m))) w.push_back(ModeWorst(r, m));
    std::sort(w.begin(), w.end());
    std::vector<double> specs;
    for (double f : {0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0, 5.0}) specs.push_back(f * plan.spec_pct);
    if (!w.empty()) {
      for (double q : {50.0, 90.0, 95.0, 99.0}) specs.push_back(Percentile(w, q));
      specs.push_back(w.back());
    }
    std::sort(specs.begin(), specs.end());
    specs.erase(std::unique(specs.begin(), specs.end()), specs.end());
    for (double s : specs) {
      YieldAtSpec y;
      y.mode = m;
      y.spec_pct = s;
      y.samples = samples.size();
      y.passed = std::uint64_t(std::upper_bound(w.begin(), w.end(), s) - w.begin());
      if (y.samples) {
        const WilsonInterval wi = Wilson(y.passed, y.samples);
        y.yield_pct = 100.0 * double(y.passed) / double(y.samples);
        y.lo_pct = 100 * wi.lo;
        y.hi_pct = 100 * wi.hi;
      }
      out.push_back(y);
    }
  }
  return out;
}

namespace {

// "+0.3 %" for relative inputs and lots, "+0.0045 abs." (SI offset) for absolute ones.
std::string DeviationText(const MonteCarloPlan& plan, const CornerVariable& v, const Corner& c, std::size_t k) {
  if (v.kind == CornerVariable::Kind::kLot) return G(100 * c.t[k] * plan.lots.at(v.key).Limit(), "%+.3g %%");
  if (v.kind == CornerVariable::Kind::kGroup) return G(kGroupZCap * c.t[k], "z %+.2f");
  const Tolerance& t = plan.tolerances[v.input];
  const double x = c.values[v.input];
  if (t.relative) {
    // The whole deviation (a lot's share included); its own part as a fraction of its limit.
    return G(100 * (x / t.nominal - 1), "%+.3g %%") + " (own " + G(c.t[k], "%+.2f") + " of limit)";
  }
  return G(x - t.nominal, "%+.3g") + " abs.";
}

std::string WorstCaseSection(const MonteCarloPlan& plan, const ResultInfo& info, const std::vector<SampleRecord>& samples,
                             const std::string& dir) {
  WorstCaseAnalysis a = FindWorstCases(plan, samples);
  if (a.supported && info.simulate) SimulateWorstCases(plan, a, info.simulate);
  const auto vars = CornerVariables(plan);
  std::ostringstream md;
  md << "## Worst case by optimisation\n\n";
  if (!a.supported) {
    md << "Not computed: " << a.why << ".\n\n";
    return md.str();
  }
  md << "Corners of the tolerance box (lots and correlation groups as single variables, each input's own deviation a "
        "variable of its own, normal inputs capped at 3 sigma) that maximise |error| at each validation point, found on "
        "the point's quadratic surrogate of the samples (sign-pattern vertices, then refinement for the quadratic terms); "
        "the worst "
     << (a.to_simulate.empty() ? 0 : a.to_simulate.size()) << " distinct corners "
     << (info.simulate ? "were simulated with real readings (one fixed noise seed)" : "are listed (not simulated: no simulator given)")
     << ". All candidates with their part values: `worst_case.csv`.\n\n";
  for (const std::string& mode : plan.modes) {
    double sampled_max = NAN;
    std::int64_t sampled_at = -1;
    for (const auto& r : samples) {
      const double w = ModeWorst(r, mode);
      if (r.status == "ok" && std::isfinite(w) && !(w <= sampled_max)) {
        sampled_max = w;
        sampled_at = r.index;
      }
    }
    md << "### " << mode << " calibration\n\nWorst sampled instrument: " << G(sampled_max, "%.3g") << " % (sample "
       << sampled_at << ").\n\n| point | predicted error | simulated at the point | simulated instrument (worst point) | "
          "spec " << plan.spec_pct << " % | main causes (predicted share of the error) |\n|---:|---:|---:|---:|---|---|\n";
    for (std::size_t i : a.to_simulate) {
      const WorstCaseCandidate& c = a.candidates[i];
      if (c.mode != mode) continue;
      md << "| p" << c.point << " | " << G(c.predicted_pct, "%+.3g") << " % (loo rms " << G(c.surrogate_rms_loo_pct, "%.2g")
         << ") | ";
      if (!c.simulated) md << "- | - | - | ";
      else if (c.status != "ok") md << "failed: " << c.reason << " | - | - | ";
      else
        md << G(c.simulated_pct, "%+.3g") << " % | " << G(c.simulated_worst_pct, "%.3g") << " % | "
           << (c.within_spec ? "within" : "**out of spec**") << " | ";
      for (std::size_t k = 0; k < std::min<std::size_t>(4, c.causes.size()); ++k) {
        const std::size_t var = c.causes[k].first;
        md << (k ? "; " : "") << vars[var].name << " " << DeviationText(plan, vars[var], c.corner, var) << " ("
           << G(c.predicted_pct != 0 ? 100 * c.causes[k].second / c.predicted_pct : NAN, "%.0f") << " %)";
      }
      md << " |\n";
    }
    double sim_max = NAN;
    for (std::size_t i : a.to_simulate)
      if (a.candidates[i].mode == mode && std::isfinite(a.candidates[i].simulated_worst_pct) &&
          !(a.candidates[i].simulated_worst_pct <= sim_max))
        sim_max = a.candidates[i].simulated_worst_pct;
    if (std::isfinite(sim_max) && std::isfinite(sampled_max))
      md << "\nThe worst simulated corner (" << G(sim_max, "%.3g") << " %) is "
         << (sim_max >= sampled_max ? "at least as bad as every sampled instrument."
                                    : "better than the worst sampled instrument: what made that sample worse is either "
                                      "not captured by the surrogates (compare predicted and simulated above) or its own "
                                      "sensor noise (the corners share one noise seed); more samples sharpen the surrogates.")
         << "\n";
    md << "\nPredicted worst |error| per validation point:";
    for (const auto& c : a.candidates)
      if (c.mode == mode) md << " p" << c.point << " " << G(std::fabs(c.predicted_pct), "%.3g") << " %;";
    md << "\n\n";
  }

  // worst_case.csv: every candidate, its corner variables and part values.
  const std::string header = SamplesCsvHeader(plan);
  std::vector<std::string> cols;
  {
    std::stringstream hs(header);
    for (std::string c; std::getline(hs, c, ',');) cols.push_back(c);
  }
  std::string csv = "mode,point,predicted_err_pct,surrogate_rms_loo_pct,simulated,status,simulated_err_pct,simulated_worst_pct,within_spec";
  for (const auto& v : vars) {
    std::string n = v.kind == CornerVariable::Kind::kLot ? "lot_" + v.key : v.kind == CornerVariable::Kind::kGroup ? "group_" + v.key : v.key;
    csv += ",t_" + n + "_of_limit";
  }
  for (std::size_t i = 0; i < plan.tolerances.size(); ++i) csv += "," + (3 + i < cols.size() ? cols[3 + i] : plan.tolerances[i].target);
  csv += "\n";
  for (const auto& c : a.candidates) {
    std::string reason = c.reason;
    for (char& ch : reason)
      if (ch == ',' || ch == '\n' || ch == '"') ch = ' ';
    csv += c.mode + "," + std::to_string(c.point) + "," + G(c.predicted_pct, "%.9g") + "," + G(c.surrogate_rms_loo_pct, "%.6g") +
           "," + (c.simulated ? "yes" : "no") + "," + (c.simulated ? c.status + (reason.empty() ? "" : ": " + reason) : "") +
           "," + G(c.simulated_pct, "%.9g") + "," + G(c.simulated_worst_pct, "%.9g") + "," +
           (c.simulated && c.status == "ok" ? (c.within_spec ? "yes" : "no") : "");
    for (double t : c.corner.t) csv += "," + G(t, "%.6g");
    for (double x : c.corner.values) csv += "," + G(x, "%.17g");
    csv += "\n";
  }
  pipeline::WriteFileAtomically((fs::path(dir) / "worst_case.csv").string(), csv);
  return md.str();
}

std::string YieldSection(const MonteCarloPlan& plan, const std::vector<SampleRecord>& samples, const std::string& dir) {
  const auto table = YieldVsSpecTable(plan, samples);
  std::string csv = "mode,spec_pct,passed,samples,yield_pct,yield_ci95_lo_pct,yield_ci95_hi_pct\n";
  for (const auto& y : table)
    csv += y.mode + "," + G(y.spec_pct, "%.9g") + "," + std::to_string(y.passed) + "," + std::to_string(y.samples) + "," +
           G(y.yield_pct, "%.6g") + "," + G(y.lo_pct, "%.6g") + "," + G(y.hi_pct, "%.6g") + "\n";
  pipeline::WriteFileAtomically((fs::path(dir) / "yield_vs_spec.csv").string(), csv);
  std::ostringstream md;
  md << "## Yield against spec\n\nShare of all " << samples.size()
     << " samples (failed ones never pass) whose worst |error| is within the spec limit, with the Wilson 95 % interval "
        "(`yield_vs_spec.csv`).\n\n";
  for (const std::string& mode : plan.modes) {
    md << "### " << mode << " calibration\n\n| spec limit | yield | 95 % interval |\n|---:|---:|---|\n";
    double at_spec = NAN;
    for (const auto& y : table) {
      if (y.mode != mode) continue;
      md << "| " << G(y.spec_pct, "%.3g") << " %" << (y.spec_pct == plan.spec_pct ? " (spec)" : "") << " | "
         << G(y.yield_pct, "%.1f") << " % | [" << G(y.lo_pct, "%.1f") << ", " << G(y.hi_pct, "%.1f") << "] % |\n";
      if (y.spec_pct == plan.spec_pct) at_spec = y.yield_pct / 100;
    }
    md << "\nSample size for a narrower interval at the observed yield at spec (" << G(100 * at_spec, "%.1f")
       << " %): ";
    md << "an interval 10 / 5 / 2 / 1 percentage points wide needs " << SamplesForWidth(at_spec, 10) << " / "
       << SamplesForWidth(at_spec, 5) << " / " << SamplesForWidth(at_spec, 2) << " / " << SamplesForWidth(at_spec, 1)
       << " samples (now " << G(samples.empty() ? NAN : WilsonWidthPct(std::uint64_t(std::llround(at_spec * double(samples.size()))), samples.size()), "%.1f")
       << " points with " << samples.size() << "; `--ci-width W` stops a run there).\n\n";
  }
  return md.str();
}

}  // namespace

std::string WorstCaseAndYieldSections(const MonteCarloPlan& plan, const ResultInfo& info,
                                      const std::vector<SampleRecord>& samples, const std::string& dir) {
  return YieldSection(plan, samples, dir) + WorstCaseSection(plan, info, samples, dir);
}

}  // namespace seedsim::montecarlo
