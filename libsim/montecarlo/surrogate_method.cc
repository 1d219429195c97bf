#include "montecarlo/surrogate_method.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <cmath>
#include <set>
#include <stdexcept>
#include <thread>

#include "montecarlo/counter_rng.h"
#include "montecarlo/sample.h"

namespace seedsim::montecarlo {

namespace {

double Term(const std::pair<int, int>& t, const std::vector<double>& z) {
  if (t.first < 0) return 1.0;
  if (t.second < 0) return z[std::size_t(t.first)];
  return z[std::size_t(t.first)] * z[std::size_t(t.second)];
}

// Linear-interpolated percentile of sorted values (as results.h's Percentile).
double SortedPercentile(const std::vector<double>& v, double q) {
  if (v.empty()) return NAN;
  const double pos = q / 100.0 * double(v.size() - 1);
  const std::size_t i = std::size_t(std::floor(pos));
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (pos - double(i)) * (v[i + 1] - v[i]);
}

// Runs f(begin, end) over [0, n) split into `threads` contiguous ranges.
template <class F>
void Parallel(std::uint64_t n, int threads, F f) {
  if (threads <= 1 || n < 2) {
    f(std::uint64_t(0), n);
    return;
  }
  std::vector<std::thread> th;
  const std::uint64_t t = std::uint64_t(threads);
  for (std::uint64_t k = 0; k < t; ++k) th.emplace_back(f, n * k / t, n * (k + 1) / t);
  for (auto& x : th) x.join();
}

}  // namespace

std::uint64_t SurrogateDrawSeed(std::uint64_t seed) { return SplitMix64(seed ^ NameId("surrogate method draws")); }

std::vector<double> SurrogateDrawValues(const MonteCarloPlan& plan, std::uint64_t seed, std::uint64_t i) {
  if (plan.sampling == Sampling::kPlain) return DrawSample(plan, SurrogateDrawSeed(seed), i, 1);
  MonteCarloPlan plain = plan;
  plain.sampling = Sampling::kPlain;
  return DrawSample(plain, SurrogateDrawSeed(seed), i, 1);
}

namespace {
double FromU(const SurrogateDrawer::Dev& v, double u);
}  // namespace

SurrogateDrawer::SurrogateDrawer(const MonteCarloPlan& plan, std::uint64_t draw_seed) : seed_(draw_seed) {
  auto dev = [](const Deviation& d) {
    Dev v;
    v.d = d;
    if (d.dist == Dist::kTruncNormal) v.a = NormalCdf(-d.tol / d.sigma), v.b = NormalCdf(d.tol / d.sigma);
    return v;
  };
  std::map<std::string, int> lot_at, group_at;
  for (const auto& [name, d] : plan.lots) {
    lot_at[name] = int(lots_.size());
    lots_.push_back({NameId("lot:" + name), dev(d)});
  }
  for (const auto& [name, rho] : plan.groups) {
    group_at[name] = int(groups_.size());
    groups_.push_back(NameId("group:" + name));
  }
  for (const Tolerance& t : plan.tolerances) {
    Input in;
    in.id = NameId("instance:" + t.target);
    in.dev = dev(t.instance);
    if (!t.lot.empty()) in.lot = lot_at.at(t.lot);
    if (!t.group.empty()) in.group = group_at.at(t.group), in.rho = plan.groups.at(t.group);
    in.nominal = t.nominal;
    in.relative = t.relative;
    inputs_.push_back(in);
  }
}

namespace {
// Deviation::FromUniform with the truncated normal's bounds precomputed (the same arithmetic).
double FromU(const SurrogateDrawer::Dev& v, double u) {
  switch (v.d.dist) {
    case Dist::kUniform: return v.d.tol * (2.0 * u - 1.0);
    case Dist::kNormal: return v.d.sigma * NormalQuantile(u);
    case Dist::kTruncNormal: return std::clamp(v.d.sigma * NormalQuantile(v.a + u * (v.b - v.a)), -v.d.tol, v.d.tol);
  }
  return 0.0;
}
}  // namespace

void SurrogateDrawer::Draw(std::uint64_t i, std::vector<double>* x) const {
  double lot[16], gz[16];
  std::vector<double> lot_big, gz_big;
  double* lp = lot;
  double* gp = gz;
  if (lots_.size() > 16) lot_big.resize(lots_.size()), lp = lot_big.data();
  if (groups_.size() > 16) gz_big.resize(groups_.size()), gp = gz_big.data();
  for (std::size_t k = 0; k < lots_.size(); ++k) lp[k] = FromU(lots_[k].second, CounterUniform(seed_, i, lots_[k].first));
  for (std::size_t k = 0; k < groups_.size(); ++k) gp[k] = NormalQuantile(CounterUniform(seed_, i, groups_[k]));
  x->resize(inputs_.size());
  for (std::size_t j = 0; j < inputs_.size(); ++j) {
    const Input& in = inputs_[j];
    double u = CounterUniform(seed_, i, in.id);
    if (in.group >= 0) {
      u = NormalCdf(std::sqrt(in.rho) * gp[in.group] + std::sqrt(1 - in.rho) * NormalQuantile(u));
      u = std::clamp(u, 1e-16, 1 - 1e-16);
    }
    double d = FromU(in.dev, u);
    if (in.lot >= 0) d += lp[in.lot];
    (*x)[j] = in.relative ? in.nominal * (1.0 + d) : in.nominal + d;
  }
}

SurrogateSet::SurrogateSet(std::vector<Surrogate> points) : points_(std::move(points)) {
  for (const auto& s : points_) shared_ = shared_ && s.mean == points_[0].mean && s.sd == points_[0].sd;
}

double SurrogateSet::Worst(const std::vector<double>& x, std::vector<double>* z, std::vector<double>* y) const {
  y->assign(points_.size(), 0.0);
  double w = 0;
  for (std::size_t v = 0; v < points_.size(); ++v) {
    const Surrogate& s = points_[v];
    if (v == 0 || !shared_) {
      z->assign(s.mean.size(), 0.0);
      for (std::size_t j = 0; j < s.mean.size() && j < x.size(); ++j) (*z)[j] = s.sd[j] > 0 ? (x[j] - s.mean[j]) / s.sd[j] : 0.0;
    }
    double yy = 0;
    for (std::size_t t = 0; t < s.terms.size(); ++t) yy += s.coef[t] * Term(s.terms[t], *z);
    (*y)[v] = yy;
    w = std::max(w, std::fabs(yy));
  }
  return w;
}

SurrogateStudy BuildSurrogateStudy(const MonteCarloPlan& plan, std::uint64_t seed, const std::vector<SampleRecord>& mc,
                                   const SurrogateMethodOptions& options) {
  SurrogateStudy st;
  st.seed = seed;
  st.draw_seed = SurrogateDrawSeed(seed);
  st.options = options;
  if (options.draws < kMinSurrogateDraws || options.draws > kMaxSurrogateDraws)
    throw std::invalid_argument("surrogate draws must be in " + std::to_string(kMinSurrogateDraws) + ".." +
                                std::to_string(kMaxSurrogateDraws));
  if (options.checks < 0 || options.checks > kMaxSurrogateChecks)
    throw std::invalid_argument("surrogate checks must be in 0.." + std::to_string(kMaxSurrogateChecks));
  const std::size_t p = plan.tolerances.size();
  const std::size_t nv = ValidationPointIndices(plan).size();
  std::vector<const SampleRecord*> ok;
  for (const auto& r : mc)
    if (r.status == "ok") ok.push_back(&r);
  st.design = ok.size();
  const bool hold = ok.size() >= 20;
  std::vector<const SampleRecord*> train, held;
  for (const SampleRecord* r : ok) {
    if (hold && r->index % 10 == 9) {
      held.push_back(r);
      st.holdout_indices.push_back(r->index);
    } else {
      train.push_back(r);
    }
  }
  st.training = train.size();
  st.holdout = held.size();
  if (train.size() < 2 * p + 2) {
    st.why = std::to_string(train.size()) + " training samples (of " + std::to_string(ok.size()) + " direct samples, " +
             std::to_string(held.size()) + " held out) for " + std::to_string(p) + " inputs; the surrogate needs at least 2p + 2 = " +
             std::to_string(2 * p + 2) + ": run more --samples";
    return st;
  }
  std::vector<SurrogateSet> sets;
  for (const std::string& m : plan.modes) {
    SurrogateModeStudy ms;
    ms.mode = m;
    auto err = [&](const SampleRecord* r, std::size_t v) { return m == "nominal" ? r->err_nominal_pct[v] : r->err_factory_pct[v]; };
    std::vector<std::vector<double>> x;
    for (const SampleRecord* r : train) x.push_back(r->values);
    try {
      for (std::size_t v = 0; v < nv; ++v) {
        std::vector<double> y;
        for (const SampleRecord* r : train) y.push_back(err(r, v));
        ms.points.push_back(FitSurrogate(x, y));
        ms.max_rms_loo = std::max(ms.max_rms_loo, ms.points.back().rms_loo);
        ms.min_q2 = std::min(ms.min_q2, ms.points.back().q2);
      }
    } catch (const std::invalid_argument& e) {
      st.why = std::string("mode ") + m + ": " + e.what();
      st.modes.clear();
      return st;
    }
    sets.emplace_back(ms.points);
    // Held-out samples: predicted against real signed errors.
    double ss = 0, mx = 0, ssw = 0;
    std::size_t n = 0;
    std::vector<double> z, yv;
    for (const SampleRecord* r : held) {
      const double w = sets.back().Worst(r->values, &z, &yv);
      const double wr = m == "nominal" ? r->worst_nominal_pct : r->worst_factory_pct;
      bool any = false;
      for (std::size_t v = 0; v < nv; ++v) {
        const double e = err(r, v);
        if (std::isnan(e)) continue;
        ss += (yv[v] - e) * (yv[v] - e);
        mx = std::max(mx, std::fabs(yv[v] - e));
        ++n;
        any = true;
      }
      if (any && !std::isnan(wr)) {
        ++ms.holdout_n;
        ssw += (w - wr) * (w - wr);
        ms.holdout_passfail_agree += (w <= plan.spec_pct) == (wr <= plan.spec_pct);
      }
    }
    if (n) {
      ms.holdout_rms = std::sqrt(ss / double(n));
      ms.holdout_max = mx;
    }
    if (ms.holdout_n) ms.holdout_worst_rms = std::sqrt(ssw / double(ms.holdout_n));
    ms.error = std::isnan(ms.holdout_rms) ? ms.max_rms_loo : std::max(ms.max_rms_loo, ms.holdout_rms);
    st.modes.push_back(std::move(ms));
  }
  // The draws: worst |error| per mode and draw.
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t n = options.draws;
  const SurrogateDrawer drawer(plan, st.draw_seed);
  std::vector<std::vector<double>> worst(st.modes.size(), std::vector<double>(n));
  Parallel(n, options.threads, [&](std::uint64_t a, std::uint64_t b) {
    std::vector<double> x, z, y;
    for (std::uint64_t i = a; i < b; ++i) {
      drawer.Draw(i, &x);
      for (std::size_t k = 0; k < sets.size(); ++k) worst[k][i] = sets[k].Worst(x, &z, &y);
    }
  });
  // Counts, tails and the check draws (first by index: the draws are independent).
  const int per = st.modes.empty() ? 0 : (options.checks + 2 * int(st.modes.size()) - 1) / (2 * int(st.modes.size()));
  std::vector<std::uint64_t> picks;
  for (std::size_t k = 0; k < st.modes.size(); ++k) {
    SurrogateModeStudy& ms = st.modes[k];
    const double spec = plan.spec_pct, e2 = 2 * ms.error;
    ms.draws = n;
    int fails = 0, near = 0;
    for (std::uint64_t i = 0; i < n; ++i) {
      const double w = worst[k][i];
      ms.passed += w <= spec;
      ms.passed_sure += w <= spec - e2;
      ms.passed_maybe += w <= spec + e2;
      if (w > spec && fails < per) {
        picks.push_back(i);
        ++fails;
      } else if (w <= spec && w >= spec - e2 && near < per) {
        picks.push_back(i);
        ++near;
      }
    }
    std::vector<double>& s = worst[k];
    std::sort(s.begin(), s.end());
    ms.p50 = SortedPercentile(s, 50);
    ms.p95 = SortedPercentile(s, 95);
    ms.p99 = SortedPercentile(s, 99);
    ms.max = s.back();
  }
  std::set<std::uint64_t> chosen;
  for (std::uint64_t i : picks)
    if (chosen.size() < std::size_t(options.checks)) chosen.insert(i);
  st.check_draws.assign(chosen.begin(), chosen.end());
  st.draw_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  st.available = true;
  return st;
}

}  // namespace seedsim::montecarlo
