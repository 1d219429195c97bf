// seedsim_dem_fit — fits the reduced-order force model to full-DEM runs and
// writes models/reduced/params.json (+ fit_points.csv). See models/reduced/README.md.
//
// Training grid: seed types 1, 2 × seven (f, A) settings from Γ = 1.46 to 3.40
// (below) × κ ∈ {0.2, 1.0, 1.8} g/cm² (--kappas), one insertion seed (--seed, recorded
// in the README), DEM warm-up until the bed is stationary. Each point's four
// shape parameters are fitted separately and become one node of the model's
// (Γ, κ) table. Held-out validation points (libsim/dem/reduced_test.cc) are
// deliberately off this grid and use other insertion seeds.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <thread>
#include <atomic>
#include <vector>


#include "dem/force_cache.h"
#include "dem/force_model.h"
#include "dem/materials.h"
#include "dem/reduced_model.h"

using namespace seedsim::dem;

namespace {

// Complex relative errors of H1..H3 (amplitude and phase: the timing of the
// impact matters to the circuit) and the relative error of the low-passed
// peak; a harmonic below 5 % of the weight in the DEM counts relative to 5 %.
double Cost(const ForceFeatures& m, const ForceFeatures& d) {
  double c = 0;
  for (int k = 1; k <= 3; ++k) {
    const std::complex<double> hm = std::polar(m.h[k], m.phase[k]), hd = std::polar(d.h[k], d.phase[k]);
    c += std::norm(hm - hd) / std::pow(std::max(d.h[k], 0.05), 2);
  }
  c += std::pow(m.lp_peak / d.lp_peak - 1, 2);
  return c;
}

// Calls body(i) for i in [0, n) on `jobs` threads, each taking the next
// index in turn (the bodies are independent and write only their own state).
template <class F>
void ParallelFor(size_t n, int jobs, const F& body) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int j = 0; j < jobs; ++j)
    pool.emplace_back([&] {
      for (size_t i; (i = next++) < n;) body(i);
    });
  for (auto& t : pool) t.join();
}

// The x in [lo, hi] where an increasing f(x) crosses target, by 14 bisection
// steps; lo if f(lo) already reaches it, hi if f(hi) does not.
template <class F>
double BisectIncreasing(const F& f, double target, double lo, double hi) {
  if (f(lo) >= target) return lo;
  if (f(hi) <= target) return hi;
  for (int it = 0; it < 14; ++it) {
    const double mid = 0.5 * (lo + hi);
    (f(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Spread of the per-cycle impulse (/ W T) over the written whole cycles.
double cycle_sd_of(const ForceWaveform& x, double f) {
  const int n = x.whole_cycles;
  if (n < 2) return 0;
  double m = 0, v = 0;
  std::vector<double> j(n);
  for (int c = 0; c < n; ++c) m += (j[c] = std::real(Harmonic(x, f, 0, c, 1)) / x.weight_n) / n;
  for (double y : j) v += (y - m) * (y - m) / (n - 1);
  return std::sqrt(v);
}

// The scatter figures of a record: the spread of its per-cycle impulse
// (/ W T) and the cycle-to-cycle scatter of its 40 Hz low-passed peak, over
// the written whole cycles (flight: over the whole cycles counted from the
// flight phase, dem::FlightPhaseCycles).
struct CycleScatter {
  double sd = 0, lp_cv = 0;
};
CycleScatter scatter_of(const ForceWaveform& x, double f, bool flight) {
  if (flight) {
    const FlightCycles c = FlightPhaseCycles(x, f);
    return {c.impulse_sd_w(), c.lp_peak_cv()};
  }
  return {cycle_sd_of(x, f), Features(x, f, 1).lp_peak_cv};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Fit the reduced-order force model to full-DEM runs"};
  std::string out = "models/reduced/params.json", points = "models/reduced/fit_points.csv";
  std::string cache_dir = "build/dem_cache";
  double patch_mm = 20;
  int cycles = 8;
  uint64_t seed = 2024;
  // Extra insertion seeds for the scatter targets at high Γ (the shapes come
  // from --seed alone): one 8-cycle record is too short to pin a scatter down.
  std::vector<uint64_t> scatter_seeds{2025, 2026};
  std::vector<double> kappas{0.2, 1.0, 1.8};  // κ nodes of the training grid, g/cm²
  double scatter_gamma_min = 2.3;
  std::string scatter_cycles = "phase0";
  double jitter_max_ms = 2.0;
  // The thick beds at high Γ whose nodes are marked unvalidated (full-DEM readings disagree).
  double unvalidated_gamma_min = 2.85, unvalidated_kappa_min = 1.8;
  app.add_option("--out", out, "parameter file to write");
  app.add_option("--points", points, "per-point fit table to write");
  app.add_option("--cache", cache_dir, "force cache directory (DEM runs are reused)");
  app.add_option("--patch-mm", patch_mm, "patch side of the DEM runs");
  app.add_option("--cycles", cycles, "written cycles per DEM run (after the warm-up)");
  app.add_option("--seed", seed, "insertion seed of the DEM runs");
  app.add_option("--scatter-seeds", scatter_seeds, "extra insertion seeds pooled into the scatter targets (Gamma >= --scatter-gamma-min)")
      ->delimiter(',');
  app.add_option("--kappas", kappas, "kappa nodes of the training grid, g/cm2 (increasing)")->delimiter(',');
  app.add_option("--scatter-gamma-min", scatter_gamma_min, "smallest Gamma whose scatter targets pool the extra seeds");
  app.add_option("--scatter-cycles", scatter_cycles,
                 "phase0: scatter terms as version 5 (cycles from the tray's phase 0); flight: trial refit from "
                 "flight-phase cycles (area transfer, jitter, width scatter; writes version 6)")
      ->check(CLI::IsMember({"phase0", "flight"}));
  app.add_option("--jitter-max-ms", jitter_max_ms, "bound of the landing jitter with --scatter-cycles flight");
  app.add_option("--unvalidated-gamma-min", unvalidated_gamma_min,
                 "nodes with at least this Gamma and --unvalidated-kappa-min are marked unvalidated (requests near "
                 "them are flagged): full-DEM readings disagree there");
  app.add_option("--unvalidated-kappa-min", unvalidated_kappa_min, "see --unvalidated-gamma-min, g/cm2");
  int jobs = 1, warmup = kWarmupUntilStationary;
  app.add_option("--jobs", jobs, "DEM runs in parallel (threads)")->check(CLI::Range(1, 16));
  app.add_option("--warmup-cycles", warmup, "DEM warm-up cycles; -1: until the bed is stationary (default)");
  int free_params = 4;
  double gamma_max = 3.5, width_max = 25.0, delay_max = 15.0;
  app.add_option("--delay-max-ms", delay_max, "largest |landing delay| allowed in the fit");
  app.add_option("--width-max-ms", width_max, "largest impact-pulse width allowed in the fit");
  app.add_option("--free", free_params, "fitted shape parameters per point: 2 (delay, width) or 4 (+ dip, recovery)")
      ->check(CLI::IsMember({2, 4}));
  app.add_option("--gamma-max", gamma_max, "points with a larger Gamma are not fitted");
  CLI11_PARSE(app, argc, argv);
  const bool flight = scatter_cycles == "flight";

  ForceCache cache(cache_dir);
  const std::string full_id = "full-v" + std::to_string(kFullModelVersion);
  struct Point {
    int type;
    double f, a, k, gamma;
    ForceFeatures dem;
    double delay, width, dip, recover, cost, scatter;
    double cycle_sd = 0, momentum_sd = 0;  // per-cycle impulse sd (DEM), fitted stored momentum, / (W T)
    double width_scatter = 0, model_lp_cv = 0;  // fitted σ; the model's per-cycle low-passed peak scatter with it
    double jitter = 0, model_cycle_sd = 0;     // fitted landing jitter, s; the model's per-cycle impulse sd with it
    double dem_lp_cv = 0;  // the DEM's low-passed peak scatter (--seed)
    double target_cycle_sd = 0, target_lp_cv = 0;  // the scatter targets: DEM figures pooled over the seeds
    // The DEM's flight-phase per-cycle impulse spread (/ W T; dem::FlightPhaseCycles), pooled over the same
    // seeds: how unevenly the bed delivers its momentum from one landing to the next.
    double flight_sd = 0;
    int target_seeds = 1;
    int warmup = 0;
  };
  std::vector<Point> pts;
  // Training settings (f Hz, A mm): Γ = 1.46, 1.63,
  // 2.04, 2.43, 2.72, 2.90, 3.40 — the flight onset, the delayed landings, the
  // broadened impacts from Γ ≈ 2.7 and the irregular / period-doubled
  // landings near 3.4. The held-out validation settings (libsim/dem/
  // reduced_test.cc) lie between them.
  const double settings[][2] = {{11, 3}, {9, 5}, {13, 3}, {11, 5}, {13, 4}, {12, 5}, {13, 5}};
  for (int type : {1, 2})
    for (const auto& fa : settings)
      for (double k : kappas)
        pts.push_back({type, fa[0], fa[1], k, Gamma(fa[0], fa[1] * 1e-3), {}, 0, 0, 0, 0, 0, 0});
  // The force request of one fit point (the DEM runs and the model checks share it).
  auto RequestFor = [&](const Point& p) {
    ForceRequest r;
    r.seed_type = p.type;
    r.freq_hz = p.f;
    r.amp_m = p.a * 1e-3;
    r.sma_g_cm2 = p.k;
    r.patch_m = patch_mm * 1e-3;
    r.duration_s = cycles / p.f;
    r.warmup_cycles = warmup;
    return r;
  };
  // Full-DEM runs first, `jobs` at a time (each run is independent and
  // deterministic, so the order does not matter); Γ <= 1 needs none.
  {
    // Largest Γ first (the longest runs), so a pool of `jobs` ends together.
    std::vector<size_t> order(pts.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) { return pts[x].gamma > pts[y].gamma; });
    ParallelFor(pts.size(), jobs, [&](size_t o) {
      const size_t i = order[o];
      if (pts[i].gamma <= 1.0) return;
      ForceRequest r = RequestFor(pts[i]);
      r.seed = seed;
      bool hit = false;
      const ForceWaveform w = cache.GetOrCompute(ForceCache::KeyFor(r, "full", full_id), [&] { return RunFullDem(r); }, &hit);
      std::fprintf(stderr, "DEM type %d f %4.1f A %.1f k %.1f: %s warm-up %d cycles%s, %.0f s\n", pts[i].type, pts[i].f,
                   pts[i].a, pts[i].k, hit ? "cached" : "new", w.warmup_cycles,
                   w.warmup_stationary ? "" : " (cap)", w.wall_s);
    });
  }

  std::FILE* tab = std::fopen(points.c_str(), "w");
  if (!tab) {
    std::fprintf(stderr, "cannot write %s\n", points.c_str());
    return 1;
  }
  std::fprintf(tab, "seed_type,f_hz,amp_mm,sma_g_cm2,gamma,dem_h1_w,dem_h2_w,dem_h3_w,dem_lp_peak_w,"
                    "delay_ms,width_ms,dip,recover_ms,cost,peak_scatter_rel,fit_h1_err,fit_h2_err,fit_h3_err,fit_lp_err,"
                    "dem_arg1_deg,fit_arg1_err_deg,dem_warmup_cycles,dem_cycle_impulse_sd_rel,momentum_sd_rel,"
                    "width_scatter_rel,dem_lp_peak_cv,model_lp_peak_cv,landing_jitter_ms,model_cycle_impulse_sd_rel,"
                    "target_cycle_impulse_sd_rel,target_lp_peak_cv,target_seeds,target_flight_impulse_sd_rel,unvalidated_node\n");
  // Per-point fits, `jobs` at a time (independent; each writes only its own Point).
  auto fit_point = [&](Point& p) {
    ForceRequest r = RequestFor(p);
    r.seed = seed;
    bool hit = false;
    const ForceWaveform w = cache.GetOrCompute(ForceCache::KeyFor(r, "full", full_id), [&] { return RunFullDem(r); }, &hit);
    p.dem = Features(w, p.f, 1);
    p.warmup = w.warmup_cycles;
    // Spread of the per-cycle impulse (/ W T) over the written cycles.
    {
      const CycleScatter c = scatter_of(w, p.f, flight);
      p.cycle_sd = c.sd;
      p.dem_lp_cv = c.lp_cv;
      p.flight_sd = FlightPhaseCycles(w, p.f).impulse_sd_w();
    }
    // Cycle-to-cycle scatter of the sampled peak.
    {
      const int n = w.whole_cycles;
      std::vector<double> mx(n, 0);
      for (size_t s = 0; s < w.force_n.size(); ++s) {
        const int c = static_cast<int>((s + 0.5) / w.sample_hz * p.f);
        if (c < n) mx[c] = std::max(mx[c], w.force_n[s]);
      }
      double m = 0, v = 0;
      for (double x : mx) m += x / n;
      for (double x : mx) v += (x - m) * (x - m) / std::max(1, n - 1);
      p.scatter = m > 0 ? std::sqrt(v) / m : 0;
    }
    if (p.gamma <= 1.0) {
      // The bed never leaves the tray: no impact, delay and width do not enter.
      p.delay = p.width = p.dip = p.recover = 0;
      p.cost = Cost(Features(RunReducedShape(r, ReducedShape{}), p.f, 1), p.dem);
      std::fprintf(stderr, "type %d f %4.1f A %.1f k %.1f G %.2f: %s DEM h1 %.3f lp %.3f (no flight) cost %.2e\n", p.type,
                   p.f, p.a, p.k, p.gamma, hit ? "(cached)" : "(new)   ", p.dem.h[1], p.dem.lp_peak, p.cost);
      return;
    }
    // Coarse grid over (delay, width) with no dip, then Nelder–Mead over
    // (delay, width, dip, recovery) from the best grid point.
    auto shape_of = [&](const double x[4]) {
      ReducedShape s;
      s.delay_s = std::clamp(x[0], -delay_max, delay_max) * 1e-3;
      s.width_s = std::clamp(x[1], 0.1, width_max) * 1e-3;
      s.dip = std::clamp(x[2], 0.0, 0.95);
      s.recover_s = std::clamp(x[3], 0.2, 30.0) * 1e-3;
      return s;
    };
    auto cost_of = [&](const double x[4]) {
      double pen = 0;  // keep the simplex inside the box
      if (x[1] < 0.1) pen += (0.1 - x[1]) * 10;
      if (x[2] < 0) pen -= x[2] * 10;
      if (x[2] > 0.95) pen += (x[2] - 0.95) * 10;
      if (x[3] < 0.2) pen += (0.2 - x[3]) * 10;
      if (x[3] > 30) pen += (x[3] - 30);
      if (x[0] < -delay_max) pen += (-delay_max - x[0]) * 10;
      if (x[0] > delay_max) pen += (x[0] - delay_max) * 10;
      if (x[1] > width_max) pen += (x[1] - width_max) * 10;
      return Cost(Features(RunReducedShape(r, shape_of(x)), p.f, 1), p.dem) + pen;
    };
    double best = 1e300, bx[4] = {0, 0.5, 0, 1};
    for (double d = -delay_max; d <= delay_max + 1e-9; d += 1.5)
      for (double wd : {0.2, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0})
        if (wd <= width_max)
        for (double dip : free_params == 4 ? std::vector<double>{0.0, 0.4, 0.8} : std::vector<double>{0.0})
          for (double tau : free_params == 4 ? std::vector<double>{3.0, 8.0, 15.0} : std::vector<double>{1.0}) {
          const double x[4] = {d, wd, dip, tau};
          const double c = cost_of(x);
          if (c < best) {
            best = c;
            std::copy(x, x + 4, bx);
          }
        }
    {
      // Nelder–Mead over the first `nd` coordinates (the others stay fixed).
      const int nd = free_params;
      double sim[5][4], val[5];
      const double step[4] = {0.3, 0.3, 0.15, 2.0};
      for (int v = 0; v <= nd; ++v) {
        std::copy(bx, bx + 4, sim[v]);
        if (v > 0) sim[v][v - 1] += step[v - 1];
        val[v] = cost_of(sim[v]);
      }
      for (int it = 0; it < 400; ++it) {
        int order[5] = {0, 1, 2, 3, 4};
        for (int i = 1; i <= nd; ++i)  // insertion sort of the simplex by cost
          for (int j = i; j > 0 && val[order[j]] < val[order[j - 1]]; --j) std::swap(order[j], order[j - 1]);
        const int hi = order[nd], lo = order[0];
        if (val[hi] - val[lo] < 1e-10) break;
        double cen[4];
        std::copy(sim[lo], sim[lo] + 4, cen);
        for (int k = 0; k < nd; ++k) {
          cen[k] = 0;
          for (int v = 0; v <= nd; ++v)
            if (v != hi) cen[k] += sim[v][k] / nd;
        }
        auto at = [&](double t, double out[4]) {
          std::copy(sim[hi], sim[hi] + 4, out);
          for (int k = 0; k < nd; ++k) out[k] = cen[k] + t * (sim[hi][k] - cen[k]);
        };
        double xr[4], xe[4], xc[4];
        at(-1, xr);
        const double fr = cost_of(xr);
        if (fr < val[lo]) {
          at(-2, xe);
          const double fe = cost_of(xe);
          if (fe < fr) {
            std::copy(xe, xe + 4, sim[hi]);
            val[hi] = fe;
          } else {
            std::copy(xr, xr + 4, sim[hi]);
            val[hi] = fr;
          }
        } else if (fr < val[order[nd - 1]]) {
          std::copy(xr, xr + 4, sim[hi]);
          val[hi] = fr;
        } else {
          at(0.5, xc);
          const double fc = cost_of(xc);
          if (fc < val[hi]) {
            std::copy(xc, xc + 4, sim[hi]);
            val[hi] = fc;
          } else {
            for (int v = 0; v <= nd; ++v)
              if (v != lo) {
                for (int k = 0; k < nd; ++k) sim[v][k] = sim[lo][k] + 0.5 * (sim[v][k] - sim[lo][k]);
                val[v] = cost_of(sim[v]);
              }
          }
        }
      }
      int b = 0;
      for (int v = 1; v <= nd; ++v)
        if (val[v] < val[b]) b = v;
      if (val[b] < best) {
        best = val[b];
        std::copy(sim[b], sim[b] + 4, bx);
      }
    }
    const ReducedShape bs = shape_of(bx);
    const double bd = bs.delay_s, bw = bs.width_s;
    p.delay = bd;
    p.width = bw;
    p.dip = bs.dip;
    p.recover = bs.recover_s;
    p.cost = best;
    {
      // Stored momentum: the DEM's per-cycle impulse spread beyond the model's
      // own (the period-2 alternation, if any): var = var_model + 2 sd_q².
      ReducedShape det = bs;
      det.scatter = 0;
      const double sm = scatter_of(RunReducedShape(r, det), p.f, flight).sd;
      p.momentum_sd = std::sqrt(std::max(0.0, p.cycle_sd * p.cycle_sd - sm * sm) / 2);
    }
    std::fprintf(stderr, "type %d f %4.1f A %.1f k %.1f G %.2f: %s DEM h1 %.3f h2 %.3f h3 %.3f lp %.3f -> delay %.3f ms width %.3f ms dip %.3f recover %.3f ms cost %.2e\n",
                 p.type, p.f, p.a, p.k, p.gamma, hit ? "(cached)" : "(new)   ", p.dem.h[1], p.dem.h[2], p.dem.h[3],
                 p.dem.lp_peak, bd * 1e3, bw * 1e3, p.dip, p.recover * 1e3, best);
  };
  ParallelFor(pts.size(), jobs, [&](size_t i) { fit_point(pts[i]); });
  // The table: one node per training point (Γ of its setting, κ), per seed type.
  ReducedParams params;
  params.model_version = flight ? 6 : 5;
  params.kappa_nodes = kappas;
  for (const auto& p : pts)
    if (p.type == 1 && p.gamma > 1.0 && p.gamma <= gamma_max) params.gamma_nodes.push_back(p.gamma);
  std::sort(params.gamma_nodes.begin(), params.gamma_nodes.end());
  params.gamma_nodes.erase(std::unique(params.gamma_nodes.begin(), params.gamma_nodes.end()), params.gamma_nodes.end());
  params.gamma_max = params.gamma_nodes.back() * 1.001;  // the largest training Γ (13 Hz / 5 mm), rounding aside
  for (int s = 0; s < 2; ++s) {
    const size_t ng = params.gamma_nodes.size(), nk = params.kappa_nodes.size();
    for (auto* t : {&params.delay_s[s], &params.width_s[s], &params.dip[s], &params.recover_s[s], &params.momentum_sd[s],
                    &params.width_scatter[s], &params.landing_jitter_s[s]})
      t->assign(ng, std::vector<double>(nk, NAN));
    params.unvalidated[s].assign(ng, std::vector<double>(nk, 0.0));
    for (const auto& p : pts) {
      if (p.type != s + 1 || p.gamma <= 1.0 || p.gamma > gamma_max) continue;
      const size_t gi = std::find(params.gamma_nodes.begin(), params.gamma_nodes.end(), p.gamma) - params.gamma_nodes.begin();
      const size_t ki = std::find(params.kappa_nodes.begin(), params.kappa_nodes.end(), p.k) - params.kappa_nodes.begin();
      if (gi >= ng || ki >= nk) continue;
      params.delay_s[s][gi][ki] = p.delay;
      params.width_s[s][gi][ki] = p.width;
      params.dip[s][gi][ki] = p.dip;
      params.recover_s[s][gi][ki] = p.recover;
      // The area transfer is not used (see the scatter pass below): the jitter carries the stored momentum.
      params.momentum_sd[s][gi][ki] = 0;
      params.landing_jitter_s[s][gi][ki] = 0;  // fitted below
      params.width_scatter[s][gi][ki] = 0;  // fitted below, with the node's final shape
    }
    // A node whose own fit stays poor (cost > 0.1, about 30 % rms feature
    // error: thick beds at Γ >= 2.9, whose 8 DEM cycles of one seed are
    // irregular, per-cycle impulse spread ~0.75 W T) takes the shape of the
    // nearest well-fitted κ node at the same Γ; its stored momentum stays its own.
    for (size_t gi = 0; gi < ng; ++gi)
      for (size_t ki = 0; ki < nk; ++ki) {
        const Point* self = nullptr;
        for (const auto& p : pts)
          if (p.type == s + 1 && p.gamma == params.gamma_nodes[gi] && p.k == params.kappa_nodes[ki]) self = &p;
        if (!self || self->cost <= 0.1) continue;
        const Point* best_p = nullptr;
        for (const auto& p : pts)
          if (p.type == s + 1 && p.gamma == params.gamma_nodes[gi] && p.cost <= 0.1 &&
              (!best_p || std::fabs(p.k - self->k) < std::fabs(best_p->k - self->k)))
            best_p = &p;
        if (!best_p) continue;
        const size_t kb = std::find(params.kappa_nodes.begin(), params.kappa_nodes.end(), best_p->k) - params.kappa_nodes.begin();
        params.delay_s[s][gi][ki] = params.delay_s[s][gi][kb];
        params.width_s[s][gi][ki] = params.width_s[s][gi][kb];
        params.dip[s][gi][ki] = params.dip[s][gi][kb];
        params.recover_s[s][gi][ki] = params.recover_s[s][gi][kb];
        // Marked, so that the model flags requests near it: the borrowed shape
        // is not this bed's (and see the thick beds below).
        params.unvalidated[s][gi][ki] = 1;
        std::fprintf(stderr, "seed type %d Gamma %.3f kappa %.1f: own fit cost %.2e > 0.1, shape of kappa %.1f used\n", s + 1,
                     params.gamma_nodes[gi], self->k, self->cost, best_p->k);
      }
    for (size_t gi = 0; gi < ng; ++gi)
      for (size_t ki = 0; ki < nk; ++ki)
        if (std::isnan(params.delay_s[s][gi][ki])) {
          std::fprintf(stderr, "no training point for seed type %d at Gamma %.4f kappa %.2f\n", s + 1, params.gamma_nodes[gi],
                       params.kappa_nodes[ki]);
          return 1;
        }
  }
  // Width scatter σ per node, with the node's final shape (a node may have
  // taken a neighbour's shape above) and its stored momentum. The circuit's envelope detector sees the
  // per-cycle maximum of the low-passed force, so σ is chosen to give the
  // model's per-cycle 40 Hz low-passed peak the DEM's relative scatter
  // (measured on the model over 2 × 48 cycles with fixed draws, so the search
  // sees a smooth function of σ; bisection on [0, 0.8]).
  {
    // Scatter targets: the DEM's per-cycle impulse sd and low-passed peak
    // scatter, averaged over --seed and, from --scatter-gamma-min, the
    // --scatter-seeds (DEM runs `jobs` at a time, through the cache).
    for (auto& p : pts) {
      p.target_cycle_sd = p.cycle_sd;
      p.target_lp_cv = p.dem_lp_cv;
    }
    {
      std::vector<std::pair<size_t, uint64_t>> extra;
      for (size_t i = 0; i < pts.size(); ++i)
        if (pts[i].gamma >= scatter_gamma_min && pts[i].gamma <= gamma_max)
          for (uint64_t sd : scatter_seeds) extra.push_back({i, sd});
      std::vector<double> ex_sd(extra.size()), ex_cv(extra.size()), ex_fsd(extra.size());
      ParallelFor(extra.size(), jobs, [&](size_t e) {
        const Point& p = pts[extra[e].first];
        ForceRequest r = RequestFor(p);
        r.seed = extra[e].second;
        bool hit = false;
        const ForceWaveform w =
            cache.GetOrCompute(ForceCache::KeyFor(r, "full", full_id), [&] { return RunFullDem(r); }, &hit);
        const CycleScatter c = scatter_of(w, p.f, flight);
        ex_sd[e] = c.sd;
        ex_cv[e] = c.lp_cv;
        ex_fsd[e] = FlightPhaseCycles(w, p.f).impulse_sd_w();
        std::fprintf(stderr, "scatter DEM type %d f %4.1f A %.1f k %.1f seed %llu: %s, cycle sd %.4f, low-passed peak scatter %.4f\n",
                     p.type, p.f, p.a, p.k, static_cast<unsigned long long>(r.seed), hit ? "cached" : "new", ex_sd[e],
                     ex_cv[e]);
      });
      for (size_t e = 0; e < extra.size(); ++e) {
        Point& p = pts[extra[e].first];
        p.target_cycle_sd += ex_sd[e];
        p.target_lp_cv += ex_cv[e];
        p.flight_sd += ex_fsd[e];
        ++p.target_seeds;
      }
      for (auto& p : pts) {
        p.target_cycle_sd /= p.target_seeds;
        p.target_lp_cv /= p.target_seeds;
        p.flight_sd /= p.target_seeds;
      }
    }
    auto fit_scatter = [&](Point& p) {
      if (p.gamma <= 1.0 || p.gamma > gamma_max) return;
      ForceRequest lr = RequestFor(p);
      lr.duration_s = 48 / p.f;
      lr.stored_momentum = true;
      lr.window_in_flight = flight;  // flight: as the pipeline's fluctuating records
      const ReducedShape base = params.Shape(p.type, p.gamma, p.k);
      // The model's per-cycle impulse spread and low-passed peak scatter
      // with area transfer q, landing jitter and width scatter σ, averaged
      // over draws 1 and 2 (fixed, so the bisections below see smooth
      // functions).
      auto stats_of = [&](double q, double jitter, double sigma) {
        ReducedShape sh = base;
        sh.momentum_sd = q;
        sh.landing_jitter_s = jitter;
        sh.scatter = sigma;
        CycleScatter m;
        for (uint64_t sd : {1, 2}) {
          lr.seed = sd;
          const CycleScatter c = scatter_of(RunReducedShape(lr, sh), p.f, flight);
          m.sd += c.sd / 2;
          m.lp_cv += c.lp_cv / 2;
        }
        return m;
      };
      auto lp_of = [&](double q, double jitter, double sigma) { return stats_of(q, jitter, sigma).lp_cv; };
      const double target = p.target_lp_cv;
      // The largest x on [0, hi] whose low-passed peak scatter lp_at(x) stays
      // within the DEM's (bisection).
      auto largest_within = [&](double hi, const auto& lp_at) {
        double a = 0, b = hi;
        for (int it = 0; it < 14; ++it) {
          const double mid = 0.5 * (a + b);
          (lp_at(mid) <= target ? a : b) = mid;
        }
        return a;
      };
      if (!flight) {
        // 1. Landing jitter: the stored momentum as irregular landing times, so
        // that the model's per-cycle impulse spreads as the DEM's (width scatter
        // off; on [0, T/4]). Passing momentum between landings instead (the area
        // transfer) would make the low-passed peak scatter ten times more than
        // the DEM's at high Γ (13 Hz / 5 mm, κ 1.0: DEM 0.023, area transfer
        // 0.27). But no more jitter than keeps the model's low-passed peak
        // scatter within the DEM's: a narrow impulse (low Γ) far from the cycle
        // boundaries needs a large shift to move any impulse across them, and
        // that shift moves the peak against the contact force's sinusoid.
        auto lp_at_jitter = [&](double j) { return lp_of(0, j, 0); };
        p.jitter = BisectIncreasing([&](double j) { return stats_of(0, j, 0).sd; }, p.target_cycle_sd, 0.0, 0.25 / p.f);
        if (p.jitter > 0 && lp_at_jitter(p.jitter) > target) p.jitter = largest_within(p.jitter, lp_at_jitter);
        p.model_cycle_sd = stats_of(0, p.jitter, 0).sd;
        // (p.momentum_sd keeps fit_point's estimate for the table; the area transfer is not used.)
      } else {
        // --scatter-cycles flight (trial, not the committed table; see
        // models/reduced/README.md).
        // 1. The area transfer (landing k delivers J + q_{k-1} - q_k) to the
        // flight-phase per-cycle impulse spread (a time shift cannot give it:
        // it stays inside its cycle), on [0, 0.3] W T, but no more than keeps
        // the model's low-passed peak scatter within the DEM's.
        auto lp_at_q = [&](double q) { return lp_of(q, 0, 0); };
        p.momentum_sd = BisectIncreasing([&](double q) { return stats_of(q, 0, 0).sd; }, p.target_cycle_sd, 0.0, 0.3);
        if (p.momentum_sd > 0 && lp_at_q(p.momentum_sd) > target) p.momentum_sd = largest_within(p.momentum_sd, lp_at_q);
        p.model_cycle_sd = stats_of(p.momentum_sd, 0, 0).sd;
        // 2. Landing jitter (on [0, --jitter-max-ms]) to the low-passed peak
        // scatter the transfer does not give: below Γ ≈ 2.4 the impulse is the
        // same every cycle, yet where on the contact force's sinusoid it lands
        // moves that peak by 1-5 %; width scatter cannot (a narrow pulse of kept
        // area passes the 40 Hz filter alike whatever its width).
        p.jitter = BisectIncreasing([&](double j) { return lp_of(p.momentum_sd, j, 0); }, target, 0.0, jitter_max_ms * 1e-3);
      }
      // 2. (flight: 3.) Width scatter, with those terms on: σ supplies the part
      // of the DEM's low-passed peak scatter they do not already give.
      const double q = flight ? p.momentum_sd : 0.0;
      p.width_scatter = BisectIncreasing([&](double sigma) { return lp_of(q, p.jitter, sigma); }, target, 0.0, 0.8);
      p.model_lp_cv = lp_of(q, p.jitter, p.width_scatter);
      std::fprintf(stderr,
                   "type %d f %4.1f A %.1f k %.1f: %s cycle impulse sd DEM %.4f, model %.4f with stored momentum %.4f W T, "
                   "landing jitter %.3f ms; low-passed peak scatter DEM %.4f, model %.4f with width scatter %.3f\n",
                   p.type, p.f, p.a, p.k, flight ? "flight-phase" : "phase-0", p.target_cycle_sd, p.model_cycle_sd, q,
                   p.jitter * 1e3, target, p.model_lp_cv, p.width_scatter);
    };
    ParallelFor(pts.size(), jobs, [&](size_t i) { fit_scatter(pts[i]); });
    for (const auto& p : pts) {
      if (p.gamma <= 1.0 || p.gamma > gamma_max) continue;
      const int s = p.type - 1;
      const size_t gi = std::find(params.gamma_nodes.begin(), params.gamma_nodes.end(), p.gamma) - params.gamma_nodes.begin();
      const size_t ki = std::find(params.kappa_nodes.begin(), params.kappa_nodes.end(), p.k) - params.kappa_nodes.begin();
      if (gi < params.gamma_nodes.size() && ki < params.kappa_nodes.size()) {
        params.width_scatter[s][gi][ki] = p.width_scatter;
        params.landing_jitter_s[s][gi][ki] = p.jitter;
        if (flight) params.momentum_sd[s][gi][ki] = p.momentum_sd;
      }
    }
  }
  // Unvalidated nodes, besides those whose own shape fit failed (above): the
  // thick beds at high Γ (Γ >= --unvalidated-gamma-min, κ >= --unvalidated-kappa-min),
  // where 64-cycle full-DEM readings read 2-6 % above the expected force's
  // for both seed types, whether the node's own fit met its features or not
  // (models/reduced/README.md, "Thick beds at high Γ"). This is a measured
  // validation boundary, not a fitted one: no figure of the fit's DEM records
  // separates these nodes from those that read within 1.2 % (13 Hz / 4 mm and
  // 11 Hz / 5 mm at κ 1.8; the flight-phase impulse spread, in
  // fit_points.csv, is 0.07 at one bad node and 0.09 at one good one).
  for (const auto& p : pts) {
    if (p.gamma <= 1.0 || p.gamma > gamma_max || p.gamma < unvalidated_gamma_min || p.k < unvalidated_kappa_min) continue;
    const size_t gi = std::find(params.gamma_nodes.begin(), params.gamma_nodes.end(), p.gamma) - params.gamma_nodes.begin();
    const size_t ki = std::find(params.kappa_nodes.begin(), params.kappa_nodes.end(), p.k) - params.kappa_nodes.begin();
    if (gi < params.gamma_nodes.size() && ki < params.kappa_nodes.size()) params.unvalidated[p.type - 1][gi][ki] = 1;
  }
  SaveReducedParams(params, out);
  // Errors of the regressed model on the training points.
  double worst = 0;
  for (const auto& p : pts) {
    ForceRequest r = RequestFor(p);
    ReducedShape s = params.Shape(p.type, p.gamma, p.k);
    s.scatter = 0;
    const ForceFeatures m = Features(RunReducedShape(r, s), p.f, 1);
    double darg = (m.phase[1] - p.dem.phase[1]) * 180 / kPi;
    darg -= 360 * std::round(darg / 360);
    double e[4];
    for (int k = 1; k <= 3; ++k) e[k - 1] = (m.h[k] - p.dem.h[k]) / std::max(p.dem.h[k], 0.05);
    e[3] = m.lp_peak / p.dem.lp_peak - 1;
    if (p.gamma > 1.0 && p.gamma <= gamma_max)
      for (double x : e) worst = std::max(worst, std::fabs(x));
    std::fprintf(tab, "%d,%.3f,%.3f,%.3f,%.4f,%.5f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%.4f,%.3e,%.4f,%.4f,%.4f,%.4f,%.4f,%.2f,%.2f,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%.4f,%d\n",
                 p.type, p.f, p.a, p.k, p.gamma, p.dem.h[1], p.dem.h[2], p.dem.h[3], p.dem.lp_peak, p.delay * 1e3,
                 p.width * 1e3, p.dip, p.recover * 1e3, p.cost, p.scatter, e[0], e[1], e[2], e[3],
                 p.dem.phase[1] * 180 / kPi, darg, p.warmup, p.cycle_sd, p.momentum_sd, p.width_scatter, p.dem_lp_cv,
                 p.model_lp_cv, p.jitter * 1e3, p.model_cycle_sd, p.target_cycle_sd, p.target_lp_cv, p.target_seeds,
                 p.flight_sd, p.gamma > 1.0 && p.gamma <= gamma_max && params.UnvalidatedWeight(p.type, p.gamma, p.k) == 1.0);
  }
  std::fclose(tab);
  std::fprintf(stderr, "wrote %s and %s; worst training error of the regressed model for 1 < Gamma <= %.2f: %.2f %%\n", out.c_str(),
               points.c_str(), gamma_max, worst * 100);
  return 0;
}
