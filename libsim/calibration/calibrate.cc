#include "calibration/calibrate.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "analysis/scatter.h"
#include "pipeline/pipeline.h"

namespace seedsim::calibration {

namespace fs = std::filesystem;

const char* const kErrorDefinition =
    "maximum over the calibration grid (seed type x f x A x kappa) of |kappa_hat - kappa| / kappa x 100 %, "
    "kappa the bed's actual seed mass per unit area (whole seeds, as a scale would weigh it), "
    "kappa_hat = g^-1(reading) from the setting's fitted curve, evaluated on repeat readings (independent "
    "force and sensor-noise seeds) that were not used for fitting";

namespace {

std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

[[maybe_unused]] std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

bool SameSetting(const Reading& r, int type, double f, double a) {
  return r.seed_type == type && r.f_hz == f && r.amp_mm == a && !r.offgrid;
}

}  // namespace

ModelChoice FitSetting(const std::vector<Reading>& readings, int seed_type, double f_hz, double amp_mm, int fit_repeats) {
  std::vector<double> x, y;
  for (const Reading& r : readings)
    if (SameSetting(r, seed_type, f_hz, amp_mm) && r.repeat < fit_repeats) {
      x.push_back(r.TrueKappa());
      y.push_back(r.reading_v);
    }
  return ChooseModel(x, y);
}

double SettingAveraging::RelativeScatter(int n_cycles) const {
  analysis::CycleScatter sc;
  sc.cycles = pilot_cycles * pilot_records;
  sc.cycle_rel = cycle_scatter_rel;
  sc.lag1_correlation = lag1_correlation;
  return sc.RelativeScatter(n_cycles);
}

CalibrationPlan LoadCalibrationPlan(const std::string& path) {
  CalibrationPlan p;
  p.base = scene::LoadScene(path);
  const scene::Scene& s = p.base;
  p.seed_types = s.cal_seed_types;
  p.freqs_hz = s.cal_freqs_hz;
  p.amps_mm = s.cal_amps_mm;
  p.repeats = s.cal_repeats;
  p.fit_repeats = s.cal_fit_repeats;
  p.master_seed = s.cal_master_seed;
  p.offgrid_freqs_hz = s.cal_offgrid_freqs_hz;
  p.offgrid_amps_mm = s.cal_offgrid_amps_mm;
  for (double k : s.sma_g_cm2)
    if (k <= 0) throw scene::SceneError(path, 0, "bed.sma_g_cm2", "calibration needs kappa > 0 (errors are % of kappa)");
  if (s.sma_g_cm2.size() < 4)
    throw scene::SceneError(path, 0, "bed.sma_g_cm2", "calibration needs at least 4 kappa values to fit a quadratic");
  return p;
}

scene::Scene ReadingScene(const scene::Scene& base, const Reading& r) {
  scene::Scene s = base;
  s.name = "reading";
  s.seed_type = r.seed_type;
  s.freq_hz = r.f_hz;
  s.amp_mm = r.amp_mm;
  s.sma_g_cm2 = {r.kappa};
  s.force_seed = r.force_seed;
  s.noise_seed = r.noise_seed;
  s.want_reading = true;
  s.want_force_csv = s.want_sensor_csv = s.want_spectra = false;
  s.node_waveforms.clear();
  return s;
}

CalibrationResult Calibrate(const CalibrationPlan& plan, const CalibrateOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CalibrationResult res;
  res.jobs = std::max(1, options.jobs);
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  // The readings, in a fixed order; seeds from (master seed, index).
  auto add = [&](int type, double f, double a, double k, int rep, bool offgrid) {
    Reading r{type, f, a, k, rep, offgrid, 0, 0};
    const std::uint64_t index = res.readings.size();
    r.force_seed = SplitMix(plan.master_seed * 2 + 0 + (index << 1)) >> 1;
    r.noise_seed = SplitMix(plan.master_seed * 2 + 1 + (index << 1)) >> 1;
    res.readings.push_back(r);
  };
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm)
        for (int rep = 0; rep < plan.repeats; ++rep)
          for (double k : kappas) add(type, f, a, k, rep, false);
  for (int type : plan.seed_types)
    for (std::size_t i = 0; i < plan.offgrid_freqs_hz.size(); ++i)
      for (int rep = plan.fit_repeats; rep < plan.repeats; ++rep)
        for (double k : kappas) add(type, plan.offgrid_freqs_hz[i], plan.offgrid_amps_mm[i], k, rep, true);

  // The adversarial readings come after the fits (their settings depend on
  // them); counted in the progress total from the start.
  const bool any_interp = [&] {
    return plan.freqs_hz.size() * plan.amps_mm.size() >= 3 && plan.adversarial_settings > 0;
  }();
  const double adversarial_total = any_interp ? double(plan.seed_types.size()) * plan.adversarial_settings *
                                                    double(plan.repeats - plan.fit_repeats) * double(kappas.size())
                                              : 0.0;
  progress::Reporter report(options.on_progress, "calibrate", double(res.readings.size()) + adversarial_total,
                            "readings");
  std::atomic<int> reused{0};
  // Pilot records of the averaging study: the scene's force model, but the
  // reduced model in place of the full DEM (its pilots would take hours).
  scene::Scene pilot_base = plan.base;
  if (pilot_base.force_model == "full") pilot_base.force_model = "reduced";
  // Workers: each owns a pipeline (and so an ngspice engine of its own).
  auto run_readings = [&](std::size_t first) {
    std::atomic<std::size_t> next{first};
    std::exception_ptr failure;
    std::mutex failure_mutex;
    auto worker = [&] {
      pipeline::Pipeline::Options po;
      po.out_dir = "";
      po.cache_dir = options.cache_dir;
      po.reduced_params_path = options.reduced_params_path;
      po.cache_max_mb = options.cache_max_mb;
      pipeline::Pipeline pipe(po);
      while (true) {
        const std::size_t i = next.fetch_add(1);
        if (i >= res.readings.size()) return;
        {
          std::lock_guard<std::mutex> lock(failure_mutex);
          if (failure) return;
        }
        Reading& r = res.readings[i];
        const scene::Scene s = ReadingScene(plan.base, r);
        try {
          const pipeline::PointResult p = pipe.Run(s).points.at(0);
          r.reading_v = p.reading_v;
          r.settled = p.settled;
          r.reading_path = p.reading_path;
          r.force_in_validated_range = p.in_validated_range;
          r.kappa_bed = p.sma_bed_g_cm2;
          r.average_cycles = p.average_cycles;
          // The averaging study's pilot estimate (on grid): auto averaging made it
          // for the reading; fixed averaging takes a pilot of its own.
          if (!r.offgrid) {
            analysis::CycleScatter sc;
            if (p.averaging == "auto") {
              sc.cycles = p.scatter_cycles;
              sc.cycle_rel = p.cycle_scatter_rel;
              sc.lag1_correlation = p.scatter_lag1;
            } else {
              sc = pipe.PilotScatter(ReadingScene(pilot_base, r), r.kappa);
            }
            r.pilot_cycles = sc.cycles;
            r.pilot_cycle_scatter_rel = sc.cycle_rel;
            r.pilot_lag1_correlation = sc.lag1_correlation;
          }
          for (const auto& st : p.stages)
            if (st.stage == "circuit" && st.status == "reused") ++reused;
        } catch (...) {
          std::lock_guard<std::mutex> lock(failure_mutex);
          if (!failure) failure = std::current_exception();
          return;
        }
        report.Advance();
      }
    };
    std::vector<std::thread> threads;
    for (int j = 0; j < res.jobs; ++j) threads.emplace_back(worker);
    for (auto& t : threads) t.join();
    if (failure) std::rethrow_exception(failure);
  };
  run_readings(0);
  res.readings_reused = reused.load();

  // Fits per setting, on the fitting repeats.
  const double kmax = *std::max_element(kappas.begin(), kappas.end());
  const double kmin = *std::min_element(kappas.begin(), kappas.end());
  double sum_sq = 0.0, sum_sq_fs = 0.0;
  int count = 0;
  for (int type : plan.seed_types) {
    std::vector<Sample> global_samples;
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm) {
        for (const Reading& r : res.readings)
          if (SameSetting(r, type, f, a) && r.repeat < plan.fit_repeats)
            global_samples.push_back({f, a, r.TrueKappa(), r.reading_v});
        SettingFit sf{type, f, a, FitSetting(res.readings, type, f, a, plan.fit_repeats), 0, 0, 0};
        double ss = 0;
        int n = 0;
        for (const Reading& r : res.readings) {
          if (!SameSetting(r, type, f, a) || r.repeat < plan.fit_repeats) continue;
          PointError e{r, 0, 0, 0, "setting"};
          e.kappa_hat = sf.model.chosen().Invert(r.reading_v, kmin, kmax);
          const double truth = r.TrueKappa();
          if (std::fabs(e.kappa_hat - truth) > 0.1 * truth)
            std::fprintf(stderr, "seedsim calibrate: outlier: seed #%d f %.4g Hz A %.4g mm kappa %.3g repeat %d: reading %.6f V -> %.4f%s\n",
                         type, f, a, r.kappa, r.repeat, r.reading_v, e.kappa_hat, r.settled ? "" : " (unsettled)");
          e.error_pct = (e.kappa_hat - truth) / truth * 100.0;
          e.error_fs_pct = (e.kappa_hat - truth) / kmax * 100.0;
          sf.max_error_pct = std::max(sf.max_error_pct, std::fabs(e.error_pct));
          sf.max_error_fs_pct = std::max(sf.max_error_fs_pct, std::fabs(e.error_fs_pct));
          ss += e.error_pct * e.error_pct;
          sum_sq += e.error_pct * e.error_pct;
          sum_sq_fs += e.error_fs_pct * e.error_fs_pct;
          ++n;
          ++count;
          res.max_error_pct = std::max(res.max_error_pct, std::fabs(e.error_pct));
          res.max_error_fs_pct = std::max(res.max_error_fs_pct, std::fabs(e.error_fs_pct));
          res.errors.push_back(e);
        }
        sf.rms_error_pct = n ? std::sqrt(ss / n) : 0.0;
        res.fits.push_back(std::move(sf));
      }
    res.global.push_back(FitGlobal(global_samples));
  }
  res.rms_error_pct = count ? std::sqrt(sum_sq / count) : 0.0;
  res.rms_error_fs_pct = count ? std::sqrt(sum_sq_fs / count) : 0.0;

  // The curve interpolation per seed type, from the settings' chosen curves.
  for (int type : plan.seed_types) {
    std::vector<CurveNode> nodes;
    for (const SettingFit& sf : res.fits)
      if (sf.seed_type == type) {
        const PolyFit& c = sf.model.chosen();
        nodes.push_back({sf.f_hz, sf.amp_mm, {c.coef[0], c.coef[1], c.degree == 2 ? c.coef[2] : 0.0}});
      }
    res.interp.push_back(nodes.size() >= 3 ? FitCurveInterpolator(nodes, kmin, kmax) : CurveInterpolator{});
  }
  // Adversarial settings: the error estimate's largest local maxima on a mesh
  // over the calibrated rectangle, at least `adversarial_spacing` apart.
  const double f_lo = *std::min_element(plan.freqs_hz.begin(), plan.freqs_hz.end());
  const double f_hi = *std::max_element(plan.freqs_hz.begin(), plan.freqs_hz.end());
  const double a_lo = *std::min_element(plan.amps_mm.begin(), plan.amps_mm.end());
  const double a_hi = *std::max_element(plan.amps_mm.begin(), plan.amps_mm.end());
  const std::size_t first_adversarial = res.readings.size();
  if (any_interp) {
    const int m = std::max(plan.adversarial_mesh, 3);
    for (std::size_t t = 0; t < plan.seed_types.size(); ++t) {
      const CurveInterpolator& ip = res.interp[t];
      if (ip.empty()) continue;
      struct Cand {
        double est, f, a;
      };
      std::vector<Cand> mesh;
      for (int i = 0; i < m; ++i)
        for (int j = 0; j < m; ++j) {
          // Mesh values rounded to 0.001 Hz / mm, so they read well and print exactly.
          const double f = std::round((f_lo + (f_hi - f_lo) * i / (m - 1)) * 1000.0) / 1000.0;
          const double a = std::round((a_lo + (a_hi - a_lo) * j / (m - 1)) * 1000.0) / 1000.0;
          bool on_grid = false;
          for (const CurveNode& n : ip.nodes) on_grid |= std::fabs(n.f_hz - f) < 1e-9 && std::fabs(n.amp_mm - a) < 1e-9;
          if (!on_grid) mesh.push_back({ip.ErrorEstimatePct(f, a, kappas), f, a});
        }
      std::stable_sort(mesh.begin(), mesh.end(), [](const Cand& x, const Cand& y) { return x.est > y.est; });
      int chosen = 0;
      std::vector<Cand> picked;
      for (const Cand& c : mesh) {
        if (chosen >= plan.adversarial_settings) break;
        bool near = false;
        for (const Cand& p : picked) {
          const double df = (c.f - p.f) / std::max(f_hi - f_lo, 1e-9), da = (c.a - p.a) / std::max(a_hi - a_lo, 1e-9);
          near |= std::sqrt(df * df + da * da) < plan.adversarial_spacing;
        }
        if (near) continue;
        picked.push_back(c);
        ++chosen;
        AdversarialSetting adv;
        adv.seed_type = plan.seed_types[t];
        adv.f_hz = c.f;
        adv.amp_mm = c.a;
        adv.gamma = PeakAcceleration(c.f, c.a);
        adv.estimate_pct = c.est;
        res.adversarial.push_back(adv);
        for (int rep = plan.fit_repeats; rep < plan.repeats; ++rep)
          for (double k : kappas) {
            add(adv.seed_type, c.f, c.a, k, rep, true);
            res.readings.back().adversarial = true;
          }
      }
      // Fewer settings than asked for (a tiny mesh): the progress total still closes.
      for (int k = chosen; k < plan.adversarial_settings; ++k)
        report.Advance(double(plan.repeats - plan.fit_repeats) * double(kappas.size()));
    }
    run_readings(first_adversarial);
  }
  // The averaging study: per on-grid setting and κ, the pilot records'
  // scatter estimates at every repeat's force seed (taken with the readings).
  {
    res.scatter_budget_rel = plan.base.scatter_budget_rel;
    for (int type : plan.seed_types)
      for (double f : plan.freqs_hz)
        for (double a : plan.amps_mm) {
          SettingAveraging best;
          bool any = false;
          int min_cycles = 0, rmin = 0, rmax = 0;
          for (double k : kappas) {
            SettingAveraging sa;
            sa.seed_type = type;
            sa.f_hz = f;
            sa.amp_mm = a;
            sa.gamma = PeakAcceleration(f, a);
            sa.kappa_g_cm2 = k;
            double sq = 0, rho = 0;
            for (const Reading& r : res.readings) {
              if (!SameSetting(r, type, f, a) || r.kappa != k) continue;
              rmin = rmin ? std::min(rmin, r.average_cycles) : r.average_cycles;
              rmax = std::max(rmax, r.average_cycles);
              if (r.pilot_cycles < 3) continue;
              ++sa.pilot_records;
              sa.pilot_cycles = r.pilot_cycles;
              sq += r.pilot_cycle_scatter_rel * r.pilot_cycle_scatter_rel;
              rho += r.pilot_lag1_correlation;
            }
            if (sa.pilot_records == 0) continue;
            sa.cycle_scatter_rel = std::sqrt(sq / sa.pilot_records);
            sa.lag1_correlation = rho / sa.pilot_records;
            sa.fixed_scatter_rel = sa.RelativeScatter(plan.base.average_cycles);
            analysis::CycleScatter pooled;
            pooled.cycles = sa.pilot_cycles * sa.pilot_records;
            pooled.cycle_rel = sa.cycle_scatter_rel;
            pooled.lag1_correlation = sa.lag1_correlation;
            sa.cycles_for_budget = pooled.CyclesForBudget(res.scatter_budget_rel);
            sa.seconds_for_budget = sa.cycles_for_budget / f;
            min_cycles = any ? std::min(min_cycles, sa.cycles_for_budget) : sa.cycles_for_budget;
            if (!any || sa.cycles_for_budget > best.cycles_for_budget ||
                (sa.cycles_for_budget == best.cycles_for_budget && sa.fixed_scatter_rel > best.fixed_scatter_rel))
              best = sa;
            any = true;
          }
          if (!any) continue;
          best.min_cycles_for_budget = min_cycles;
          best.readings_cycles_min = rmin;
          best.readings_cycles_max = rmax;
          res.averaging.push_back(best);
        }
  }
  report.Finish();
  res.readings_reused = reused.load();

  // The global model on held-out on-grid repeats; the off-grid settings
  // (fixed and adversarial) with the global model and the interpolation.
  double off_ss = 0, goff_ss = 0;
  int off_n = 0;
  for (const Reading& r : res.readings) {
    if (r.repeat < plan.fit_repeats) continue;
    const std::size_t gi = std::size_t(std::find(plan.seed_types.begin(), plan.seed_types.end(), r.seed_type) -
                                       plan.seed_types.begin());
    const double k_hat = res.global[gi].Invert(r.reading_v, r.f_hz, r.amp_mm, kmin, kmax);
    const double truth = r.TrueKappa();
    const double err = (k_hat - truth) / truth * 100.0;
    if (!r.offgrid) {
      res.global_max_error_pct = std::max(res.global_max_error_pct, std::fabs(err));
      continue;
    }
    res.errors.push_back({r, k_hat, err, (k_hat - truth) / kmax * 100.0, "global"});
    res.global_offgrid_max_error_pct = std::max(res.global_offgrid_max_error_pct, std::fabs(err));
    goff_ss += err * err;
    double used_err = err;
    if (!res.interp[gi].empty()) {
      const double ki = res.interp[gi].Invert(r.reading_v, r.f_hz, r.amp_mm, kmin, kmax);
      used_err = (ki - truth) / truth * 100.0;
      res.errors.push_back({r, ki, used_err, (ki - truth) / kmax * 100.0, "interp"});
    }
    for (AdversarialSetting& adv : res.adversarial)
      if (r.adversarial && adv.seed_type == r.seed_type && adv.f_hz == r.f_hz && adv.amp_mm == r.amp_mm) {
        adv.max_error_pct = std::max(adv.max_error_pct, std::fabs(used_err));
        adv.global_max_error_pct = std::max(adv.global_max_error_pct, std::fabs(err));
        res.adversarial_max_error_pct = std::max(res.adversarial_max_error_pct, std::fabs(used_err));
      }
    res.offgrid_max_error_pct = std::max(res.offgrid_max_error_pct, std::fabs(used_err));
    off_ss += used_err * used_err;
    ++off_n;
  }
  res.offgrid_rms_error_pct = off_n ? std::sqrt(off_ss / off_n) : 0.0;
  res.global_offgrid_rms_error_pct = off_n ? std::sqrt(goff_ss / off_n) : 0.0;
  res.gate_error_pct = std::max(res.max_error_pct, res.offgrid_max_error_pct);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

}  // namespace seedsim::calibration
