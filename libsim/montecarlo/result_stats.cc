#include "montecarlo/result_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace seedsim::montecarlo {

double Mean(const std::vector<double>& v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}
double Sd(const std::vector<double>& v) {
  if (v.size() < 2) return NAN;
  const double m = Mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

ResultSet SplitRecords(const MonteCarloPlan& plan, const std::vector<SampleRecord>& mc, const std::vector<SampleRecord>& gum) {
  ResultSet rs;
  rs.plan = &plan;
  rs.mc = &mc;
  for (const auto& r : mc) {
    if (r.status == "ok") rs.ok.push_back(&r);
    else ++rs.failed;
  }
  rs.vidx = ValidationPointIndices(plan);
  for (const auto& g : gum) rs.gum[g.index] = &g;
  for (std::size_t v = 0; v < rs.vidx.size(); ++v)
    if (rs.vidx[v] == plan.gum_point) rs.gum_v = v;
  rs.gum_complete = plan.gum && rs.gum.count(0) && int(rs.gum.size()) == GumTaskCount(plan);
  return rs;
}

double WorstError(const SampleRecord& r, const std::string& mode) {
  return mode == "nominal" ? r.worst_nominal_pct : r.worst_factory_pct;
}
double PointError(const SampleRecord& r, const std::string& mode, std::size_t v) {
  return mode == "nominal" ? r.err_nominal_pct[v] : r.err_factory_pct[v];
}

YieldStats ComputeYield(const ResultSet& rs, const std::string& mode) {
  YieldStats st;
  st.mode = mode;
  for (const SampleRecord* r : rs.ok) {
    const double w = WorstError(*r, mode);
    if (std::isnan(w)) continue;
    st.worst.push_back(w);
    if (w <= rs.plan->spec_pct) ++st.passed;
  }
  st.evaluated = rs.mc->size();  // failed samples count as not passing
  st.ci = Wilson(st.passed, st.evaluated);
  st.yield_pct = st.evaluated ? 100.0 * double(st.passed) / double(st.evaluated) : NAN;
  st.mean = Mean(st.worst);
  st.sd = Sd(st.worst);
  st.p1 = Percentile(st.worst, 1);
  st.p50 = Percentile(st.worst, 50);
  st.p95 = Percentile(st.worst, 95);
  st.p99 = Percentile(st.worst, 99);
  st.max = st.worst.empty() ? NAN : *std::max_element(st.worst.begin(), st.worst.end());
  st.p95_ci = QuantileCi(st.worst, 0.95);
  st.p99_ci = QuantileCi(st.worst, 0.99);
  st.yield_vs_spec = YieldVsSpec(st.worst, st.evaluated);
  return st;
}

std::vector<InputSet> PlanSets(const MonteCarloPlan& plan) {
  std::vector<InputSet> sets;
  for (const auto& [name, dev] : plan.lots) {
    InputSet s{"lot " + name, {}};
    for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
      if (plan.tolerances[i].lot == name) s.members.push_back(i);
    if (!s.members.empty()) sets.push_back(s);
  }
  for (const auto& [name, rho] : plan.groups) {
    InputSet s{"group " + name, {}};
    for (std::size_t i = 0; i < plan.tolerances.size(); ++i)
      if (plan.tolerances[i].group == name) s.members.push_back(i);
    if (!s.members.empty()) sets.push_back(s);
  }
  return sets;
}

// On the signed per-point errors (the worst |error| is not linear in the
// inputs: a centred error's |.| hides every correlation), the shares of the
// points averaged with their error variances as weights: each point's shares
// add up to its R², so the averages add up to the weighted R².
ModeRanking RankMode(const ResultSet& rs, const std::string& mode) {
  const std::size_t p = rs.plan->tolerances.size();
  ModeRanking mr;
  mr.sets = PlanSets(*rs.plan);
  std::vector<double> agg(p, 0.0), sgn(p, 0.0), set_agg(mr.sets.size(), 0.0);
  double wsum = 0, r2w = 0, floor_share = NAN;
  bool sup = true;
  std::string method = "none (no validation point with varying error)";
  for (std::size_t v = 0; v < rs.vidx.size(); ++v) {
    std::vector<std::vector<double>> x;
    std::vector<double> y;
    for (const SampleRecord* r : rs.ok) {
      const double e = PointError(*r, mode, v);
      if (std::isnan(e)) continue;
      x.push_back(r->values);
      y.push_back(e);
    }
    const double var = y.size() > 1 ? Sd(y) * Sd(y) : 0.0;
    if (!(var > 0)) continue;
    const ContributionRanking cr = RankContributions(x, y, mr.sets);
    method = cr.method;
    if (!cr.supported) {
      sup = false;
      continue;
    }
    floor_share = std::isnan(floor_share) ? cr.noise_floor_share : std::max(floor_share, cr.noise_floor_share);
    for (std::size_t k = 0; k < p; ++k) agg[k] += var * cr.share[k], sgn[k] += var * cr.src[k];
    for (std::size_t k = 0; k < mr.sets.size(); ++k) set_agg[k] += var * cr.set_share[k];
    wsum += var;
    r2w += var * cr.r2;
  }
  if (!sup) {
    std::fill(agg.begin(), agg.end(), 0.0);
    std::fill(set_agg.begin(), set_agg.end(), 0.0);
    wsum = 0;
  }
  for (double& a : agg) a = wsum > 0 ? a / wsum : 0.0;
  for (double& a : set_agg) a = wsum > 0 ? a / wsum : 0.0;
  for (double& a : sgn) a = a > 0 ? 1.0 : a < 0 ? -1.0 : 0.0;
  mr.supported = sup && wsum > 0;
  mr.method = mr.supported
                  ? method + "; on the signed error of each validation point, averaged over the points weighted by their error variance"
                  : method;
  mr.share = agg;
  mr.sign = sgn;
  mr.set_share = set_agg;
  mr.noise_floor = floor_share;
  mr.r2 = wsum > 0 ? r2w / wsum : NAN;
  mr.share_sum = std::accumulate(agg.begin(), agg.end(), 0.0);
  return mr;
}

namespace {

// Central differences from the run pairs: u, c, u_i(y) per input, and whether
// the pair moved any reading beyond the numerical floor.
void Sensitivities(const ResultSet& rs, const std::string& mode, GumBudget& b, std::vector<double>& ulot,
                   std::vector<double>& uinst) {
  const MonteCarloPlan& plan = *rs.plan;
  const std::size_t p = plan.tolerances.size();
  b.rows.assign(p, {});
  ulot.assign(p, 0.0);
  uinst.assign(p, 0.0);
  b.floor_v = ReadingFloorV(plan);
  for (std::size_t i = 0; i < p; ++i) {
    const Tolerance& t = plan.tolerances[i];
    GumRow& row = b.rows[i];
    row.input = i;
    row.u = t.StandardUncertaintySi(plan.lots);
    const double scale = t.relative ? std::fabs(t.nominal) : 1.0;
    uinst[i] = t.instance.StandardUncertainty() * scale;
    ulot[i] = t.lot.empty() ? 0.0 : plan.lots.at(t.lot).StandardUncertainty() * scale;
    const SampleRecord* lo = rs.gum.at(std::int64_t(2 * i + 1));
    const SampleRecord* hi = rs.gum.at(std::int64_t(2 * i + 2));
    if (lo->status != "ok" || hi->status != "ok") b.runs_ok = false;
    row.c = row.u > 0 ? (PointError(*hi, mode, rs.gum_v) - PointError(*lo, mode, rs.gum_v)) / (2 * row.u) : 0.0;
    row.u_y = std::fabs(row.c) * row.u;
    double dv = 0;
    for (int q : GumPoints(plan))
      if (std::size_t(q) < hi->readings_v.size() && std::size_t(q) < lo->readings_v.size())
        dv = std::max(dv, std::fabs(hi->readings_v[std::size_t(q)] - lo->readings_v[std::size_t(q)]) / 2);
    row.below_floor = !(dv >= std::sqrt(2.0) * b.floor_v);  // half-difference under 2 sd of its jitter
  }
}

// u_c² with the lot and group covariances; the Type A repeatability row added.
void CombinedVariance(const ResultSet& rs, const std::string& mode, const std::vector<double>& ulot,
                      const std::vector<double>& uinst, GumBudget& b) {
  const MonteCarloPlan& plan = *rs.plan;
  const std::size_t p = plan.tolerances.size();
  double uc2 = 0;
  for (std::size_t i = 0; i < p; ++i) uc2 += b.rows[i].u_y * b.rows[i].u_y;
  for (std::size_t i = 0; i < p; ++i)
    for (std::size_t k = i + 1; k < p; ++k) {
      const Tolerance& a = plan.tolerances[i];
      const Tolerance& t = plan.tolerances[k];
      double cov = 0;
      if (!a.lot.empty() && a.lot == t.lot) cov += ulot[i] * ulot[k];
      if (!a.group.empty() && a.group == t.group) cov += plan.groups.at(a.group) * uinst[i] * uinst[k];
      uc2 += 2 * b.rows[i].c * b.rows[k].c * cov;
    }
  // Type A: sensor-noise repeatability of one reading (gum_repeatability.h).
  for (int r = 0; r < GumRepeatCount(plan); ++r) {
    const SampleRecord* rr = rs.gum.at(std::int64_t(GumFirstRepeatTask(plan) + r));
    b.rep_y.push_back(rr->status == "ok" ? PointError(*rr, mode, rs.gum_v) : NAN);
  }
  b.type_a = RepeatabilityFromOutputs(b.rep_y);
  uc2 += b.type_a.u * b.type_a.u;
  b.uc2 = uc2;
  b.uc = std::sqrt(std::max(0.0, uc2));
  b.signed_share.assign(p, 0.0);
  for (std::size_t i = 0; i < p; ++i)
    b.signed_share[i] = uc2 > 0 ? (b.rows[i].c < 0 ? -1.0 : 1.0) * b.rows[i].u_y * b.rows[i].u_y / uc2 : 0.0;
}

// The same quantity from the Monte Carlo samples, and the JCGM 101 §8 check.
void CheckAgainstMonteCarlo(const ResultSet& rs, const std::string& mode, GumBudget& b) {
  std::vector<std::vector<double>> xx;
  for (const SampleRecord* r : rs.ok) {
    const double y = PointError(*r, mode, rs.gum_v);
    if (std::isnan(y)) continue;
    b.ymc.push_back(y);
    xx.push_back(r->values);
  }
  b.ylo = Percentile(b.ymc, 2.5), b.yhi = Percentile(b.ymc, 97.5);
  const double l = b.uc > 0 ? std::floor(std::log10(b.uc)) - 1 : 0;  // u_c to 2 significant digits
  b.delta = 0.5 * std::pow(10.0, l);
  b.dlo = std::fabs(b.y0 - b.U - b.ylo), b.dhi = std::fabs(b.y0 + b.U - b.yhi);
  // The Monte Carlo endpoints are themselves uncertain: standard deviation of
  // a 2.5 % / 97.5 % sample quantile, sqrt(p(1-p)/M)/f(y_p), with the density
  // f from a normal of the Monte Carlo sd (conservative for LHS). JCGM 101
  // §7.9 wants 2 s_end <= delta before comparing.
  b.s_end = b.ymc.size() > 1 ? std::sqrt(0.025 * 0.975 / double(b.ymc.size())) * Sd(b.ymc) / 0.05844094433345147 : INFINITY;
  b.agree = b.dlo <= b.delta && b.dhi <= b.delta && 2 * b.s_end <= b.delta;
  b.disagree = std::max(b.dlo, b.dhi) > b.delta + 2 * b.s_end;
  b.mc_rank = RankContributions(xx, b.ymc);
}

}  // namespace

GumBudget ComputeGum(const ResultSet& rs, const std::string& mode) {
  const MonteCarloPlan& plan = *rs.plan;
  GumBudget b;
  b.mode = mode;
  b.y0 = PointError(*rs.gum.at(0), mode, rs.gum_v);
  b.runs_ok = std::isfinite(b.y0);
  std::vector<double> ulot, uinst;
  Sensitivities(rs, mode, b, ulot, uinst);
  CombinedVariance(rs, mode, ulot, uinst, b);
  b.nu_eff = EffectiveDof(b.uc, b.type_a.u, b.type_a.dof);  // Welch–Satterthwaite; Type B rows: infinite
  b.k95 = CoverageFactor95(b.nu_eff);
  b.U = b.k95 * b.uc;
  CheckAgainstMonteCarlo(rs, mode, b);
  // Capped worst-case corner (linear, from the sensitivities).
  for (std::size_t i = 0; i < plan.tolerances.size(); ++i) {
    const Tolerance& t = plan.tolerances[i];
    double lim = t.instance.Limit() + (t.lot.empty() ? 0.0 : plan.lots.at(t.lot).Limit());
    if (t.relative) lim *= std::fabs(t.nominal);
    b.corner += std::fabs(b.rows[i].c) * lim;
  }
  for (const GumRow& r : b.rows) b.floored += r.below_floor ? 1 : 0;
  std::sort(b.rows.begin(), b.rows.end(), [](const GumRow& x, const GumRow& y) { return x.u_y > y.u_y; });
  return b;
}

std::vector<WorstInstrument> WorstInstruments(const ResultSet& rs, const std::string& mode) {
  const MonteCarloPlan& plan = *rs.plan;
  std::vector<const SampleRecord*> s = rs.ok;
  std::sort(s.begin(), s.end(), [&](auto a, auto b) { return WorstError(*a, mode) > WorstError(*b, mode); });
  if (s.size() > std::size_t(plan.corners)) s.resize(std::size_t(plan.corners));
  std::vector<WorstInstrument> out;
  for (const SampleRecord* r : s) {
    WorstInstrument w{r->index, WorstError(*r, mode), {}};
    for (std::size_t i = 0; i < plan.tolerances.size(); ++i) {
      const double u = plan.tolerances[i].StandardUncertaintySi(plan.lots);
      w.deviations.push_back({u > 0 ? (r->values[i] - plan.tolerances[i].nominal) / u : 0.0, i});
    }
    std::sort(w.deviations.begin(), w.deviations.end(), [](auto a, auto b) { return std::fabs(a.first) > std::fabs(b.first); });
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace seedsim::montecarlo
