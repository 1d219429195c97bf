#include "calibration/calibrate.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "analysis/scatter.h"
#include "base/log.h"
#include "base/number_format.h"
#include "base/splitmix64.h"
#include "pipeline/pipeline.h"

namespace seedsim::calibration {

namespace fs = std::filesystem;

const char* const kErrorDefinition =
    "maximum over the calibration grid (seed type x f x A x kappa) of |kappa_hat - kappa| / kappa x 100 %, "
    "kappa the bed's actual seed mass per unit area (whole seeds, as a scale would weigh it), "
    "kappa_hat = g^-1(reading) from the setting's fitted curve, evaluated on repeat readings (independent "
    "force and sensor-noise seeds) that were not used for fitting";

namespace {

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

namespace {

// Appends the reading (type, f, a, κ, repeat) with its seeds from (master seed, index).
void AddReading(const CalibrationPlan& plan, CalibrationResult& res, int type, double f, double a, double k, int rep,
                bool offgrid) {
  Reading r{type, f, a, k, rep, offgrid, 0, 0};
  const std::uint64_t index = res.readings.size();
  r.force_seed = base::SplitMix64(plan.master_seed * 2 + 0 + (index << 1)) >> 1;
  r.noise_seed = base::SplitMix64(plan.master_seed * 2 + 1 + (index << 1)) >> 1;
  res.readings.push_back(r);
}

// The on-grid readings and the fixed off-grid ones, in a fixed order.
void AddGridReadings(const CalibrationPlan& plan, CalibrationResult& res) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm)
        for (int rep = 0; rep < plan.repeats; ++rep)
          for (double k : kappas) AddReading(plan, res, type, f, a, k, rep, false);
  for (int type : plan.seed_types)
    for (std::size_t i = 0; i < plan.offgrid_freqs_hz.size(); ++i)
      for (int rep = plan.fit_repeats; rep < plan.repeats; ++rep)
        for (double k : kappas) AddReading(plan, res, type, plan.offgrid_freqs_hz[i], plan.offgrid_amps_mm[i], k, rep, true);
}

// Makes the readings on worker threads, each owning a pipeline (and so an
// ngspice engine of its own).
class ReadingRunner {
 public:
  ReadingRunner(const CalibrationPlan& plan, const CalibrateOptions& options, CalibrationResult& res,
                progress::Reporter& report)
      : plan_(plan), options_(options), res_(res), report_(report), pilot_base_(plan.base) {
    // Pilot records of the averaging study: the scene's force model, but the
    // reduced model in place of the full DEM (its pilots would take hours).
    if (pilot_base_.force_model == "full") pilot_base_.force_model = "reduced";
  }

  // Makes readings [first, end); rethrows the first failure.
  void Run(std::size_t first) {
    next_ = first;
    failure_ = nullptr;
    std::vector<std::thread> threads;
    for (int j = 0; j < res_.jobs; ++j) threads.emplace_back([this] { Worker(); });
    for (auto& t : threads) t.join();
    if (failure_) std::rethrow_exception(failure_);
  }

  // Readings whose circuit stage came from the cache.
  int reused() const { return reused_.load(); }

 private:
  void Worker() {
    pipeline::Pipeline::Options po;
    po.out_dir = "";
    po.cache_dir = options_.cache_dir;
    po.reduced_params_path = options_.reduced_params_path;
    po.cache_max_mb = options_.cache_max_mb;
    pipeline::Pipeline pipe(po);
    while (true) {
      const std::size_t i = next_.fetch_add(1);
      if (i >= res_.readings.size()) return;
      {
        std::lock_guard<std::mutex> lock(failure_mutex_);
        if (failure_) return;
      }
      try {
        Measure(pipe, res_.readings[i]);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex_);
        if (!failure_) failure_ = std::current_exception();
        return;
      }
      report_.Advance();
    }
  }

  void Measure(pipeline::Pipeline& pipe, Reading& r) {
    const pipeline::PointResult p = pipe.Run(ReadingScene(plan_.base, r)).points.at(0);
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
        sc = pipe.PilotScatter(ReadingScene(pilot_base_, r), r.kappa);
      }
      r.pilot_cycles = sc.cycles;
      r.pilot_cycle_scatter_rel = sc.cycle_rel;
      r.pilot_lag1_correlation = sc.lag1_correlation;
    }
    for (const auto& st : p.stages)
      if (st.stage == "circuit" && st.status == pipeline::StageStatus::kReused) ++reused_;
  }

  const CalibrationPlan& plan_;
  const CalibrateOptions& options_;
  CalibrationResult& res_;
  progress::Reporter& report_;
  scene::Scene pilot_base_;
  std::atomic<std::size_t> next_{0};
  std::exception_ptr failure_;  // guarded by failure_mutex_
  std::mutex failure_mutex_;
  std::atomic<int> reused_{0};
};

// The κ range of the plan, g/cm².
struct KappaRange {
  double min = 0.0, max = 0.0;
  explicit KappaRange(const std::vector<double>& kappas)
      : min(*std::min_element(kappas.begin(), kappas.end())), max(*std::max_element(kappas.begin(), kappas.end())) {}
};

// Sums over the held-out on-grid errors, % of κ and % of full scale.
struct ErrorSums {
  double sq = 0.0, sq_fs = 0.0;
  int count = 0;
};

// The setting's fit on its fitting repeats (and its samples added to
// `global_samples`), its held-out errors appended to res.errors.
SettingFit FitAndScoreSetting(const CalibrationPlan& plan, CalibrationResult& res, int type, double f, double a,
                              std::vector<Sample>& global_samples, ErrorSums& sums, const CalibrateOptions& options) {
  const KappaRange kr(plan.base.sma_g_cm2);
  for (const Reading& r : res.readings)
    if (SameSetting(r, type, f, a) && r.repeat < plan.fit_repeats)
      global_samples.push_back({f, a, r.TrueKappa(), r.reading_v});
  SettingFit sf{type, f, a, FitSetting(res.readings, type, f, a, plan.fit_repeats), 0, 0, 0};
  double ss = 0;
  int n = 0;
  for (const Reading& r : res.readings) {
    if (!SameSetting(r, type, f, a) || r.repeat < plan.fit_repeats) continue;
    PointError e{r, 0, 0, 0, "setting"};
    e.kappa_hat = sf.model.chosen().Invert(r.reading_v, kr.min, kr.max);
    const double truth = r.TrueKappa();
    if (std::fabs(e.kappa_hat - truth) > 0.1 * truth) {
      const std::string m = base::Format("outlier: seed #%d f %.4g Hz A %.4g mm kappa %.3g repeat %d: reading %.6f V -> %.4f%s",
                                         type, f, a, r.kappa, r.repeat, r.reading_v, e.kappa_hat,
                                         r.settled ? "" : " (unsettled)");
      if (options.on_warning) options.on_warning(m);
      else log::Warning(m);
    }
    e.error_pct = (e.kappa_hat - truth) / truth * 100.0;
    e.error_fs_pct = (e.kappa_hat - truth) / kr.max * 100.0;
    sf.max_error_pct = std::max(sf.max_error_pct, std::fabs(e.error_pct));
    sf.max_error_fs_pct = std::max(sf.max_error_fs_pct, std::fabs(e.error_fs_pct));
    ss += e.error_pct * e.error_pct;
    sums.sq += e.error_pct * e.error_pct;
    sums.sq_fs += e.error_fs_pct * e.error_fs_pct;
    ++n;
    ++sums.count;
    res.max_error_pct = std::max(res.max_error_pct, std::fabs(e.error_pct));
    res.max_error_fs_pct = std::max(res.max_error_fs_pct, std::fabs(e.error_fs_pct));
    res.errors.push_back(e);
  }
  sf.rms_error_pct = n ? std::sqrt(ss / n) : 0.0;
  return sf;
}

// Fits per setting, on the fitting repeats; the global model per seed type.
void FitSettings(const CalibrationPlan& plan, CalibrationResult& res, const CalibrateOptions& options) {
  ErrorSums sums;
  for (int type : plan.seed_types) {
    std::vector<Sample> global_samples;
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm) res.fits.push_back(FitAndScoreSetting(plan, res, type, f, a, global_samples, sums, options));
    res.global.push_back(FitGlobal(global_samples));
  }
  res.rms_error_pct = sums.count ? std::sqrt(sums.sq / sums.count) : 0.0;
  res.rms_error_fs_pct = sums.count ? std::sqrt(sums.sq_fs / sums.count) : 0.0;
}

// The curve interpolation per seed type, from the settings' chosen curves.
void FitInterpolation(const CalibrationPlan& plan, CalibrationResult& res) {
  const KappaRange kr(plan.base.sma_g_cm2);
  for (int type : plan.seed_types) {
    std::vector<CurveNode> nodes;
    for (const SettingFit& sf : res.fits)
      if (sf.seed_type == type) {
        const PolyFit& c = sf.model.chosen();
        nodes.push_back({sf.f_hz, sf.amp_mm, {c.coef[0], c.coef[1], c.degree == 2 ? c.coef[2] : 0.0}});
      }
    res.interp.push_back(nodes.size() >= 3 ? FitCurveInterpolator(nodes, kr.min, kr.max) : CurveInterpolator{});
  }
}

// The calibrated rectangle, Hz × mm.
struct Rectangle {
  double f_lo, f_hi, a_lo, a_hi;
  explicit Rectangle(const CalibrationPlan& plan)
      : f_lo(*std::min_element(plan.freqs_hz.begin(), plan.freqs_hz.end())),
        f_hi(*std::max_element(plan.freqs_hz.begin(), plan.freqs_hz.end())),
        a_lo(*std::min_element(plan.amps_mm.begin(), plan.amps_mm.end())),
        a_hi(*std::max_element(plan.amps_mm.begin(), plan.amps_mm.end())) {}
};

struct Candidate {
  double est, f, a;  // error estimate %, Hz, mm
};

// The error estimate at the off-node points of an m × m mesh over the
// rectangle, largest first.
std::vector<Candidate> MeshCandidates(const CurveInterpolator& ip, const Rectangle& box, int m,
                                      const std::vector<double>& kappas) {
  std::vector<Candidate> mesh;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) {
      // Mesh values rounded to 0.001 Hz / mm, so they read well and print exactly.
      const double f = std::round((box.f_lo + (box.f_hi - box.f_lo) * i / (m - 1)) * 1000.0) / 1000.0;
      const double a = std::round((box.a_lo + (box.a_hi - box.a_lo) * j / (m - 1)) * 1000.0) / 1000.0;
      bool on_grid = false;
      for (const CurveNode& n : ip.nodes) on_grid |= std::fabs(n.f_hz - f) < 1e-9 && std::fabs(n.amp_mm - a) < 1e-9;
      if (!on_grid) mesh.push_back({ip.ErrorEstimatePct(f, a, kappas), f, a});
    }
  std::stable_sort(mesh.begin(), mesh.end(), [](const Candidate& x, const Candidate& y) { return x.est > y.est; });
  return mesh;
}

// Adversarial settings: the error estimate's largest local maxima on a mesh
// over the calibrated rectangle, at least `adversarial_spacing` apart; their
// held-out readings are appended to res.readings.
void AddAdversarialReadings(const CalibrationPlan& plan, CalibrationResult& res, progress::Reporter& report) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  const Rectangle box(plan);
  const int m = std::max(plan.adversarial_mesh, 3);
  for (std::size_t t = 0; t < plan.seed_types.size(); ++t) {
    const CurveInterpolator& ip = res.interp[t];
    if (ip.empty()) continue;
    int chosen = 0;
    std::vector<Candidate> picked;
    for (const Candidate& c : MeshCandidates(ip, box, m, kappas)) {
      if (chosen >= plan.adversarial_settings) break;
      bool near = false;
      for (const Candidate& p : picked) {
        const double df = (c.f - p.f) / std::max(box.f_hi - box.f_lo, 1e-9);
        const double da = (c.a - p.a) / std::max(box.a_hi - box.a_lo, 1e-9);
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
          AddReading(plan, res, adv.seed_type, c.f, c.a, k, rep, true);
          res.readings.back().adversarial = true;
        }
    }
    // Fewer settings than asked for (a tiny mesh): the progress total still closes.
    for (int k = chosen; k < plan.adversarial_settings; ++k)
      report.Advance(double(plan.repeats - plan.fit_repeats) * double(kappas.size()));
  }
}

// The averaging study at one on-grid setting and κ from the pilot records'
// scatter estimates at every repeat's force seed; pilot_records 0: none.
// Widens [rmin, rmax] to the readings' averaging cycles (rmin 0: unset).
SettingAveraging AveragingAt(const CalibrationPlan& plan, const CalibrationResult& res, int type, double f, double a,
                             double k, int& rmin, int& rmax) {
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
  if (sa.pilot_records == 0) return sa;
  sa.cycle_scatter_rel = std::sqrt(sq / sa.pilot_records);
  sa.lag1_correlation = rho / sa.pilot_records;
  sa.fixed_scatter_rel = sa.RelativeScatter(plan.base.average_cycles);
  analysis::CycleScatter pooled;
  pooled.cycles = sa.pilot_cycles * sa.pilot_records;
  pooled.cycle_rel = sa.cycle_scatter_rel;
  pooled.lag1_correlation = sa.lag1_correlation;
  sa.cycles_for_budget = pooled.CyclesForBudget(res.scatter_budget_rel);
  sa.seconds_for_budget = sa.cycles_for_budget / f;
  return sa;
}

// The averaging study: per on-grid setting, the κ needing the most cycles.
void AveragingStudy(const CalibrationPlan& plan, CalibrationResult& res) {
  res.scatter_budget_rel = plan.base.scatter_budget_rel;
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm) {
        SettingAveraging best;
        bool any = false;
        int min_cycles = 0, rmin = 0, rmax = 0;
        for (double k : plan.base.sma_g_cm2) {
          const SettingAveraging sa = AveragingAt(plan, res, type, f, a, k, rmin, rmax);
          if (sa.pilot_records == 0) continue;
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

// The global model on held-out on-grid repeats; the off-grid settings
// (fixed and adversarial) with the global model and the interpolation.
void OffgridErrors(const CalibrationPlan& plan, CalibrationResult& res) {
  const KappaRange kr(plan.base.sma_g_cm2);
  double off_ss = 0, goff_ss = 0;
  int off_n = 0;
  for (const Reading& r : res.readings) {
    if (r.repeat < plan.fit_repeats) continue;
    const std::size_t gi = std::size_t(std::find(plan.seed_types.begin(), plan.seed_types.end(), r.seed_type) -
                                       plan.seed_types.begin());
    const double k_hat = res.global[gi].Invert(r.reading_v, r.f_hz, r.amp_mm, kr.min, kr.max);
    const double truth = r.TrueKappa();
    const double err = (k_hat - truth) / truth * 100.0;
    if (!r.offgrid) {
      res.global_max_error_pct = std::max(res.global_max_error_pct, std::fabs(err));
      continue;
    }
    res.errors.push_back({r, k_hat, err, (k_hat - truth) / kr.max * 100.0, "global"});
    res.global_offgrid_max_error_pct = std::max(res.global_offgrid_max_error_pct, std::fabs(err));
    goff_ss += err * err;
    double used_err = err;
    if (!res.interp[gi].empty()) {
      const double ki = res.interp[gi].Invert(r.reading_v, r.f_hz, r.amp_mm, kr.min, kr.max);
      used_err = (ki - truth) / truth * 100.0;
      res.errors.push_back({r, ki, used_err, (ki - truth) / kr.max * 100.0, "interp"});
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
}

}  // namespace

CalibrationResult Calibrate(const CalibrationPlan& plan, const CalibrateOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CalibrationResult res;
  res.jobs = std::max(1, options.jobs);
  AddGridReadings(plan, res);
  // The adversarial readings come after the fits (their settings depend on
  // them); counted in the progress total from the start.
  const bool any_interp = plan.freqs_hz.size() * plan.amps_mm.size() >= 3 && plan.adversarial_settings > 0;
  const double adversarial_total = any_interp ? double(plan.seed_types.size()) * plan.adversarial_settings *
                                                    double(plan.repeats - plan.fit_repeats) *
                                                    double(plan.base.sma_g_cm2.size())
                                              : 0.0;
  progress::Reporter report(options.on_progress, "calibrate", double(res.readings.size()) + adversarial_total,
                            "readings");
  ReadingRunner runner(plan, options, res, report);
  runner.Run(0);
  res.readings_reused = runner.reused();
  FitSettings(plan, res, options);
  FitInterpolation(plan, res);
  if (any_interp) {
    const std::size_t first_adversarial = res.readings.size();
    AddAdversarialReadings(plan, res, report);
    runner.Run(first_adversarial);
  }
  AveragingStudy(plan, res);
  report.Finish();
  res.readings_reused = runner.reused();
  OffgridErrors(plan, res);
  res.gate_error_pct = std::max(res.max_error_pct, res.offgrid_max_error_pct);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

}  // namespace seedsim::calibration
