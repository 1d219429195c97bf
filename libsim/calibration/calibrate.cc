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

#include "pipeline/pipeline.h"

namespace seedsim::calibration {

namespace fs = std::filesystem;

const char* const kErrorDefinition =
    "maximum over the calibration grid (seed type x f x A x kappa) of |kappa_hat - kappa| / kappa x 100 %, "
    "kappa_hat = g^-1(reading) from the setting's fitted curve, evaluated on repeat readings (independent "
    "force and sensor-noise seeds) that were not used for fitting";

namespace {

std::uint64_t SplitMix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::string G(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

bool SameSetting(const Reading& r, int type, double f, double a) {
  return r.seed_type == type && r.f_hz == f && r.amp_mm == a && !r.offgrid;
}

}  // namespace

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

  // Workers: each owns a pipeline (and so an ngspice engine of its own).
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<int> reused{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    pipeline::Pipeline pipe({"", options.cache_dir, false});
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
        r.force_in_validated_range = p.in_validated_range;
        for (const auto& st : p.stages)
          if (st.stage == "circuit" && st.status == "reused") ++reused;
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        return;
      }
      const std::size_t n = ++done;
      if (options.progress && (n % 20 == 0 || n == res.readings.size()))
        std::fprintf(stderr, "seedsim calibrate: %zu/%zu readings\n", n, res.readings.size());
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < res.jobs; ++j) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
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
        std::vector<double> x, y;
        for (const Reading& r : res.readings)
          if (SameSetting(r, type, f, a) && r.repeat < plan.fit_repeats) {
            x.push_back(r.kappa);
            y.push_back(r.reading_v);
            global_samples.push_back({f, a, r.kappa, r.reading_v});
          }
        SettingFit sf{type, f, a, ChooseModel(x, y), 0, 0, 0};
        double ss = 0;
        int n = 0;
        for (const Reading& r : res.readings) {
          if (!SameSetting(r, type, f, a) || r.repeat < plan.fit_repeats) continue;
          PointError e{r, 0, 0, 0, "setting"};
          e.kappa_hat = sf.model.chosen().Invert(r.reading_v, kmin, kmax);
          if (std::fabs(e.kappa_hat - r.kappa) > 0.1 * r.kappa)
            std::fprintf(stderr, "seedsim calibrate: outlier: seed #%d f %.4g Hz A %.4g mm kappa %.3g repeat %d: reading %.6f V -> %.4f%s\n",
                         type, f, a, r.kappa, r.repeat, r.reading_v, e.kappa_hat, r.settled ? "" : " (unsettled)");
          e.error_pct = (e.kappa_hat - r.kappa) / r.kappa * 100.0;
          e.error_fs_pct = (e.kappa_hat - r.kappa) / kmax * 100.0;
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
  // The global model on held-out on-grid repeats and on the off-grid settings.
  double off_ss = 0;
  int off_n = 0;
  for (const Reading& r : res.readings) {
    if (r.repeat < plan.fit_repeats) continue;
    const std::size_t gi = std::size_t(std::find(plan.seed_types.begin(), plan.seed_types.end(), r.seed_type) -
                                       plan.seed_types.begin());
    const double k_hat = res.global[gi].Invert(r.reading_v, r.f_hz, r.amp_mm, kmin, kmax);
    const double err = (k_hat - r.kappa) / r.kappa * 100.0;
    if (r.offgrid) {
      res.errors.push_back({r, k_hat, err, (k_hat - r.kappa) / kmax * 100.0, "global"});
      res.offgrid_max_error_pct = std::max(res.offgrid_max_error_pct, std::fabs(err));
      off_ss += err * err;
      ++off_n;
    } else {
      res.global_max_error_pct = std::max(res.global_max_error_pct, std::fabs(err));
    }
  }
  res.offgrid_rms_error_pct = off_n ? std::sqrt(off_ss / off_n) : 0.0;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return res;
}

// ---------------------------------------------------------------------------
// Outputs
// ---------------------------------------------------------------------------
namespace {

// A minimal SVG line/scatter plot.
class SvgPlot {
 public:
  SvgPlot(std::string title, std::string xlabel, std::string ylabel, double x0, double x1, double y0, double y1)
      : title_(std::move(title)), xl_(std::move(xlabel)), yl_(std::move(ylabel)), x0_(x0), x1_(x1), y0_(y0), y1_(y1) {}
  void Line(const std::vector<double>& x, const std::vector<double>& y, const std::string& color, double width = 1.5,
            const std::string& dash = "") {
    std::ostringstream s;
    s << "<polyline fill=\"none\" stroke=\"" << color << "\" stroke-width=\"" << width << "\"";
    if (!dash.empty()) s << " stroke-dasharray=\"" << dash << "\"";
    s << " points=\"";
    for (std::size_t i = 0; i < x.size(); ++i) s << X(x[i]) << "," << Y(y[i]) << " ";
    s << "\"/>\n";
    body_ += s.str();
  }
  void Points(const std::vector<double>& x, const std::vector<double>& y, const std::string& color) {
    std::ostringstream s;
    for (std::size_t i = 0; i < x.size(); ++i)
      s << "<circle cx=\"" << X(x[i]) << "\" cy=\"" << Y(y[i]) << "\" r=\"2.5\" fill=\"" << color << "\"/>\n";
    body_ += s.str();
  }
  void Label(double x, double y, const std::string& text, const std::string& color) {
    body_ += "<text x=\"" + G(X(x)) + "\" y=\"" + G(Y(y)) + "\" font-size=\"11\" fill=\"" + color + "\">" + text + "</text>\n";
  }
  void Rect(double x, double y, double w, double h, const std::string& fill, const std::string& text) {
    body_ += "<rect x=\"" + G(X(x)) + "\" y=\"" + G(Y(y + h)) + "\" width=\"" + G(X(x + w) - X(x)) + "\" height=\"" +
             G(Y(y) - Y(y + h)) + "\" fill=\"" + fill + "\" stroke=\"#fff\"/>\n";
    body_ += "<text x=\"" + G(X(x + w / 2)) + "\" y=\"" + G(Y(y + h / 2) + 4) +
             "\" font-size=\"12\" text-anchor=\"middle\">" + text + "</text>\n";
  }
  std::string Render() const {
    std::ostringstream s;
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << kW << "\" height=\"" << kH
      << "\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
      << "<text x=\"" << kW / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">" << title_ << "</text>\n"
      << "<rect x=\"" << kL << "\" y=\"" << kT << "\" width=\"" << kW - kL - kR << "\" height=\"" << kH - kT - kB
      << "\" fill=\"none\" stroke=\"#333\"/>\n";
    for (int i = 0; i <= 4; ++i) {
      const double xv = x0_ + (x1_ - x0_) * i / 4, yv = y0_ + (y1_ - y0_) * i / 4;
      s << "<text x=\"" << X(xv) << "\" y=\"" << kH - kB + 15 << "\" font-size=\"11\" text-anchor=\"middle\">" << G(xv)
        << "</text>\n<text x=\"" << kL - 5 << "\" y=\"" << Y(yv) + 4 << "\" font-size=\"11\" text-anchor=\"end\">"
        << G(std::round(yv * 1e4) / 1e4) << "</text>\n";
    }
    s << "<text x=\"" << kW / 2 << "\" y=\"" << kH - 5 << "\" text-anchor=\"middle\" font-size=\"12\">" << xl_
      << "</text>\n<text x=\"14\" y=\"" << kH / 2 << "\" font-size=\"12\" transform=\"rotate(-90 14 " << kH / 2
      << ")\" text-anchor=\"middle\">" << yl_ << "</text>\n"
      << body_ << "</svg>\n";
    return s.str();
  }

 private:
  static constexpr double kW = 520, kH = 360, kL = 70, kR = 20, kT = 30, kB = 45;
  double X(double x) const { return kL + (x - x0_) / (x1_ - x0_) * (kW - kL - kR); }
  double Y(double y) const { return kH - kB - (y - y0_) / (y1_ - y0_) * (kH - kT - kB); }
  std::string title_, xl_, yl_;
  double x0_, x1_, y0_, y1_;
  std::string body_;
};

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"};

}  // namespace

void WriteCalibrationOutputs(const CalibrationPlan& plan, const CalibrationResult& res, const std::string& dir) {
  using pipeline::WriteFileAtomically;
  const fs::path d(dir);
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  const double kmin = *std::min_element(kappas.begin(), kappas.end());
  const double kmax = *std::max_element(kappas.begin(), kappas.end());
  // calibration.csv
  {
    std::ostringstream s;
    s << "seed_type,freq_hz,amp_mm,model_degree,c0_v,c1_v_per_g_cm2,c2_v_per_g2_cm4,residual_sd_v,"
         "conf_band95_mean_v,pred_band95_mean_v,f_statistic,p_value,max_error_pct,rms_error_pct,"
         "max_error_fs_pct,choice\n";
    for (const SettingFit& f : res.fits) {
      const PolyFit& c = f.model.chosen();
      double conf = 0;
      for (double k : kappas) conf += c.ConfidenceHalfWidth(k, plan.band_level);
      conf /= double(kappas.size());
      s << f.seed_type << "," << G(f.f_hz) << "," << G(f.amp_mm) << "," << c.degree << "," << G(c.coef[0]) << ","
        << G(c.coef[1]) << "," << G(c.degree == 2 ? c.coef[2] : 0.0) << "," << G(c.residual_sd) << "," << G(conf)
        << "," << G(f.model.chosen_degree == 2 ? f.model.mean_pred_halfwidth_quadratic : f.model.mean_pred_halfwidth_linear)
        << "," << G(f.model.f_statistic) << "," << G(f.model.p_value) << "," << G(f.max_error_pct) << ","
        << G(f.rms_error_pct) << "," << G(f.max_error_fs_pct) << ",\"" << f.model.reason << "\"\n";
    }
    WriteFileAtomically((d / "calibration.csv").string(), s.str());
  }
  // global.csv
  {
    std::ostringstream s;
    s << "seed_type,kappa_power,basis,coef_v,residual_sd_v\n";
    const char* basis[] = {"1", "u", "v", "u^2", "u*v", "v^2"};
    for (std::size_t t = 0; t < plan.seed_types.size(); ++t)
      for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 6; ++i)
          s << plan.seed_types[t] << "," << j << "," << basis[i] << "," << G(res.global[t].coef[std::size_t(j * 6 + i)])
            << "," << G(res.global[t].residual_sd) << "\n";
    WriteFileAtomically((d / "global.csv").string(), s.str());
  }
  // errors.csv and readings.csv
  {
    std::ostringstream s;
    s << "seed_type,freq_hz,amp_mm,sma_g_cm2,repeat,offgrid,reading_v,sma_estimate_g_cm2,error_pct,error_fs_pct,model\n";
    for (const PointError& e : res.errors)
      s << e.reading.seed_type << "," << G(e.reading.f_hz) << "," << G(e.reading.amp_mm) << "," << G(e.reading.kappa)
        << "," << e.reading.repeat << "," << (e.reading.offgrid ? 1 : 0) << "," << G(e.reading.reading_v) << ","
        << G(e.kappa_hat) << "," << G(e.error_pct) << "," << G(e.error_fs_pct) << "," << e.model << "\n";
    WriteFileAtomically((d / "errors.csv").string(), s.str());
    std::ostringstream r;
    r << "seed_type,freq_hz,amp_mm,sma_g_cm2,repeat,offgrid,force_seed,noise_seed,reading_v,settled\n";
    for (const Reading& x : res.readings)
      r << x.seed_type << "," << G(x.f_hz) << "," << G(x.amp_mm) << "," << G(x.kappa) << "," << x.repeat << ","
        << (x.offgrid ? 1 : 0) << "," << x.force_seed << "," << x.noise_seed << "," << G(x.reading_v) << ","
        << (x.settled ? 1 : 0) << "\n";
    WriteFileAtomically((d / "readings.csv").string(), r.str());
  }
  // summary.json
  const SettingFit* worst = nullptr;
  for (const SettingFit& f : res.fits)
    if (!worst || f.max_error_pct > worst->max_error_pct) worst = &f;
  nlohmann::json per_setting = nlohmann::json::array();
  for (const SettingFit& f : res.fits)
    per_setting.push_back({{"seed_type", f.seed_type}, {"freq_hz", f.f_hz}, {"amp_mm", f.amp_mm},
                           {"model_degree", f.model.chosen_degree}, {"max_error_pct", f.max_error_pct},
                           {"rms_error_pct", f.rms_error_pct}, {"max_error_fs_pct", f.max_error_fs_pct}});
  int unsettled = 0, outside = 0;
  for (const Reading& r : res.readings) {
    unsettled += !r.settled;
    outside += !r.force_in_validated_range;
  }
  nlohmann::json summary = {
      {"max_error_pct", res.max_error_pct},
      {"rms_error_pct", res.rms_error_pct},
      {"max_error_fs_pct", res.max_error_fs_pct},
      {"rms_error_fs_pct", res.rms_error_fs_pct},
      {"error_definition", kErrorDefinition},
      {"offgrid_max_error_pct", res.offgrid_max_error_pct},
      {"offgrid_rms_error_pct", res.offgrid_rms_error_pct},
      {"global_model_max_error_pct_on_grid", res.global_max_error_pct},
      {"worst_setting", worst ? nlohmann::json{{"seed_type", worst->seed_type}, {"freq_hz", worst->f_hz},
                                               {"amp_mm", worst->amp_mm}, {"max_error_pct", worst->max_error_pct}}
                              : nlohmann::json()},
      {"per_setting", per_setting},
      {"grid", {{"seed_types", plan.seed_types}, {"freqs_hz", plan.freqs_hz}, {"amps_mm", plan.amps_mm},
                {"sma_g_cm2", kappas}, {"repeats", plan.repeats}, {"fit_repeats", plan.fit_repeats},
                {"offgrid_freqs_hz", plan.offgrid_freqs_hz}, {"offgrid_amps_mm", plan.offgrid_amps_mm}}},
      {"seeds", {{"master_seed", plan.master_seed},
                 {"rule", "force and noise seeds of reading i derive from (master_seed, i); all listed in readings.csv"}}},
      {"force_model", plan.base.force_model},
      {"readings", res.readings.size()},
      {"unsettled_readings", unsettled},
      {"readings_outside_force_model_validated_range", outside},
      {"wall_s", res.wall_s},
      {"jobs", res.jobs}};
  WriteFileAtomically((d / "summary.json").string(), summary.dump(2) + "\n");

  // Plots: reading vs κ with fit and prediction band, one per (seed type, f).
  std::ostringstream md;
  md << "# Calibration report\n\n"
     << "Scene: `" << plan.base.path << "`, force model `" << plan.base.force_model << "`, " << res.readings.size()
     << " readings (" << plan.repeats << " repeats per point; repeats 0.." << plan.fit_repeats - 1
     << " fit, the rest held out), " << res.jobs << " workers, " << G(std::round(res.wall_s * 100) / 100) << " s.\n\n"
     << "**Measurement error** (our definition; the paper gives none): " << kErrorDefinition << ".\n\n"
     << "| figure | value |\n|---|---:|\n"
     << "| headline: max error, % of reading (held-out repeats, on grid) | " << G(res.max_error_pct) << " |\n"
     << "| RMS error, % of reading | " << G(res.rms_error_pct) << " |\n"
     << "| max error, % of full scale (" << G(kmax) << " g/cm²) | " << G(res.max_error_fs_pct) << " |\n"
     << "| global (f, A) model: max error on grid, % of reading | " << G(res.global_max_error_pct) << " |\n"
     << "| global model at off-grid settings: max / RMS, % of reading | " << G(res.offgrid_max_error_pct) << " / "
     << G(res.offgrid_rms_error_pct) << " |\n";
  if (worst)
    md << "| worst setting | seed #" << worst->seed_type << ", " << G(worst->f_hz) << " Hz, " << G(worst->amp_mm)
       << " mm: " << G(worst->max_error_pct) << " % |\n";
  md << "| unsettled readings | " << unsettled << " |\n"
     << "| readings outside the force model's validated range | " << outside << " of " << res.readings.size()
     << " |\n\n";
  md << "## Calibration curves\n\nReading (V) against κ (g/cm²): held-out readings as points, the chosen fit as a "
        "line and its 95 % prediction band dashed. Chosen model per setting in `calibration.csv`.\n\n";
  double vmin = 1e9, vmax = -1e9;
  for (const Reading& r : res.readings) {
    vmin = std::min(vmin, r.reading_v);
    vmax = std::max(vmax, r.reading_v);
  }
  const double pad = 0.05 * (vmax - vmin + 1e-6);
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz) {
      SvgPlot plot("seed #" + std::to_string(type) + ", f = " + G(f) + " Hz", "SMA kappa (g/cm2)", "reading (V)", 0.0,
                   kmax * 1.05, vmin - pad, vmax + pad);
      int ci = 0;
      for (double a : plan.amps_mm) {
        const std::string color = kColors[ci++ % 5];
        for (const SettingFit& sf : res.fits) {
          if (sf.seed_type != type || sf.f_hz != f || sf.amp_mm != a) continue;
          std::vector<double> x, y, lo, hi;
          for (int i = 0; i <= 40; ++i) {
            const double k = kmin + (kmax - kmin) * i / 40.0;
            x.push_back(k);
            y.push_back(sf.model.chosen().Eval(k));
            const double h = sf.model.chosen().PredictionHalfWidth(k, plan.band_level);
            lo.push_back(y.back() - h);
            hi.push_back(y.back() + h);
          }
          plot.Line(x, y, color);
          plot.Line(x, lo, color, 0.8, "3,3");
          plot.Line(x, hi, color, 0.8, "3,3");
          plot.Label(x.back() - 0.35, y.back(), "A=" + G(a) + " mm", color);
          std::vector<double> px, py;
          for (const Reading& r : res.readings)
            if (SameSetting(r, type, f, a) && r.repeat >= plan.fit_repeats) {
              px.push_back(r.kappa);
              py.push_back(r.reading_v);
            }
          plot.Points(px, py, color);
        }
      }
      const std::string name = "curve_seed" + std::to_string(type) + "_f" + G(f) + ".svg";
      WriteFileAtomically((d / name).string(), plot.Render());
      md << "![" << name << "](" << name << ")\n";
    }
  // Error map over f × A per seed type.
  md << "\n## Error map\n\nMax |error| (% of reading) per setting, held-out repeats.\n\n";
  for (int type : plan.seed_types) {
    SvgPlot map("max error (% of reading), seed #" + std::to_string(type), "f (Hz)", "A (mm)",
                plan.freqs_hz.front() - 0.5, plan.freqs_hz.back() + 0.5, plan.amps_mm.front() - 0.5,
                plan.amps_mm.back() + 0.5);
    md << "| seed #" << type << " | ";
    for (double a : plan.amps_mm) md << "A = " << G(a) << " mm | ";
    md << "\n|---|";
    for (std::size_t i = 0; i < plan.amps_mm.size(); ++i) md << "---:|";
    md << "\n";
    for (double f : plan.freqs_hz) {
      md << "| " << G(f) << " Hz | ";
      for (double a : plan.amps_mm)
        for (const SettingFit& sf : res.fits)
          if (sf.seed_type == type && sf.f_hz == f && sf.amp_mm == a) {
            const double e = sf.max_error_pct, t = std::min(1.0, e / 3.5);
            char fill[16];
            std::snprintf(fill, sizeof fill, "#%02x%02x%02x", 255, int(255 * (1 - t)), int(255 * (1 - t)));
            char txt[16];
            std::snprintf(txt, sizeof txt, "%.2f", e);
            map.Rect(f - 0.5, a - 0.5, 1.0, 1.0, fill, txt);
            md << txt << " | ";
          }
      md << "\n";
    }
    const std::string name = "error_map_seed" + std::to_string(type) + ".svg";
    WriteFileAtomically((d / name).string(), map.Render());
    md << "\n![" << name << "](" << name << ")\n\n";
  }
  md << "## Files\n\n`calibration.csv` (coefficients, bands, chosen model per setting), `global.csv` (global model "
        "over f and A), `errors.csv` (every held-out and off-grid point), `readings.csv` (every reading with its "
        "seeds), `summary.json`.\n";
  WriteFileAtomically((d / "report.md").string(), md.str());
}

}  // namespace seedsim::calibration
