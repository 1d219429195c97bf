// The files of a calibration report: tables (CSV), summary.json, report.md and
// its SVG plots (drawn with plot/svg_chart.h). report.md holds results only
// (no wall times or worker counts), so regenerating it on another machine, or
// with another --jobs, leaves it unchanged; timing goes to summary.json.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "base/number_format.h"

#include "calibration/calibrate.h"
#include "pipeline/pipeline.h"
#include "plot/svg_chart.h"
#include "seedsim/version.h"
#include "spice/ngspice_version.h"

namespace seedsim::calibration {

namespace fs = std::filesystem;

namespace {

std::string G(double v) { return base::FormatSignificant(v, 10); }

bool SameSetting(const Reading& r, int type, double f, double a) {
  return r.seed_type == type && r.f_hz == f && r.amp_mm == a && !r.offgrid;
}

// A percentage in a report table: three significant figures (1.05, 0.975,
// 0.0312); the CSV and JSON files keep full precision.
std::string Pct(double v) { return base::FormatSignificant(v, 3); }

// The reference line of CurvePlot's panel 2, V at κ: through the amplitudes'
// mean fitted reading at the smallest and the largest κ.
struct ReferenceLine {
  double kmin, kmax, r0 = 0, r1 = 0;
  ReferenceLine(const CalibrationResult& res, int type, double f, double kmin_, double kmax_)
      : kmin(kmin_), kmax(kmax_) {
    int nfit = 0;
    for (const SettingFit& sf : res.fits)
      if (sf.seed_type == type && sf.f_hz == f) {
        r0 += sf.model.chosen().Eval(kmin);
        r1 += sf.model.chosen().Eval(kmax);
        ++nfit;
      }
    if (nfit > 0) r0 /= nfit, r1 /= nfit;
  }
  double operator()(double k) const { return kmax > kmin ? r0 + (r1 - r0) * (k - kmin) / (kmax - kmin) : r0; }
};

// The largest prediction half-width and held-out residual at (type, f), mV.
double ResidualExtent(const CalibrationPlan& plan, const CalibrationResult& res, int type, double f, double kmin,
                      double kmax) {
  double rmax = 0;
  for (const SettingFit& sf : res.fits) {
    if (sf.seed_type != type || sf.f_hz != f) continue;
    const PolyFit& fit = sf.model.chosen();
    for (int i = 0; i <= 40; ++i)
      rmax = std::max(rmax, fit.PredictionHalfWidth(kmin + (kmax - kmin) * i / 40.0, plan.band_level) * 1e3);
    for (const Reading& r : res.readings)
      if (SameSetting(r, type, f, sf.amp_mm) && r.repeat >= plan.fit_repeats)
        rmax = std::max(rmax, std::fabs(r.reading_v - fit.Eval(r.TrueKappa())) * 1e3);
  }
  return rmax;
}

// CurvePlot's three panels.
struct CurvePanels {
  plot::Chart curve, dev, resid;
};

// One amplitude's fit (line and band) and held-out readings (dots) in every
// panel; `dodge` shifts its residual dots in κ.
void AddAmplitude(CurvePanels& p, const CalibrationPlan& plan, const CalibrationResult& res, const SettingFit& sf,
                  const ReferenceLine& ref, const std::string& colour, double dodge) {
  const PolyFit& fit = sf.model.chosen();
  const double kmin = ref.kmin, kmax = ref.kmax;
  std::vector<double> x, y, lo, hi, dy, dlo, dhi, rlo, rhi;
  for (int i = 0; i <= 40; ++i) {
    const double k = kmin + (kmax - kmin) * i / 40.0;
    const double h = fit.PredictionHalfWidth(k, plan.band_level);
    x.push_back(k);
    y.push_back(fit.Eval(k));
    lo.push_back(y.back() - h);
    hi.push_back(y.back() + h);
    dy.push_back((y.back() - ref(k)) * 1e3);
    dlo.push_back(dy.back() - h * 1e3);
    dhi.push_back(dy.back() + h * 1e3);
    rlo.push_back(-h * 1e3);
    rhi.push_back(h * 1e3);
  }
  // One legend entry per amplitude: its band's swatch, its line, its dots.
  const std::string label = "A = " + G(sf.amp_mm) + " mm" + (sf.model.chosen_degree == 2 ? " (quadratic)" : " (linear)");
  p.curve.Band({x, lo, hi, colour, label, 0.16});
  p.dev.Band({x, dlo, dhi, colour, label, 0.16});
  p.resid.Band({x, rlo, rhi, colour, label, 0.0});  // outlines: the amplitudes' bands overlap here
  p.curve.Line({label, x, y, colour, 1.8, ""});
  p.dev.Line({label, x, dy, colour, 1.8, ""});
  std::vector<double> px, py, pd, prx, pr;
  for (const Reading& r : res.readings)
    if (SameSetting(r, sf.seed_type, sf.f_hz, sf.amp_mm) && r.repeat >= plan.fit_repeats) {
      px.push_back(r.TrueKappa());
      py.push_back(r.reading_v);
      pd.push_back((r.reading_v - ref(r.TrueKappa())) * 1e3);
      prx.push_back(r.TrueKappa() + dodge);
      pr.push_back((r.reading_v - fit.Eval(r.TrueKappa())) * 1e3);
    }
  p.curve.Points({label, px, py, colour, 3.0, ""});
  p.dev.Points({label, px, pd, colour, 3.0, ""});
  p.resid.Points({label, prx, pr, colour, 3.0, ""});
}

// Three panels per (seed type, f), one colour per amplitude, each reading
// alone: (1) reading against κ (fit line, 95 % prediction band, held-out
// readings); (2) the same less one straight reference line, in mV, where the
// amplitudes' curves, which lie on top of each other in (1), come apart; (3)
// the held-out readings' residuals from their own fit, with each fit's band
// drawn as outlines (filled bands of four amplitudes overlap into grey).
std::string CurvePlot(const CalibrationPlan& plan, const CalibrationResult& res, int type, double f, double kmin,
                      double kmax) {
  // κ axis from 0 to a tick past κ_max, so points at the ends are not cut.
  double x0 = 0, x1 = kmax * 1.04;
  plot::NiceRange(&x0, &x1, 6);
  const std::string kappa_label = "SMA κ, the bed's actual (g/cm²)";
  const std::string band = G(plan.band_level * 100) + " %";
  const ReferenceLine ref(res, type, f, kmin, kmax);
  // Residual axis: symmetric about zero, a little past the widest band and
  // the largest residual, so no outline runs along the frame.
  const double rmax = ResidualExtent(plan, res, type, f, kmin, kmax);
  double ry0 = -rmax * 1.08, ry1 = rmax * 1.08;
  plot::NiceRange(&ry0, &ry1, 4);
  CurvePanels p{plot::Chart({.title = "seed #" + std::to_string(type) + ", f = " + G(f) + " Hz: reading against κ",
                             .x_label = kappa_label,
                             .y_label = "reading (V)",
                             .width_px = 760,
                             .height_px = 300,
                             .x_min = x0,
                             .x_max = x1}),
                plot::Chart({.title = "less a straight line (the mean fit at κ = " + G(kmin) + " and " + G(kmax) + ")",
                             .x_label = kappa_label,
                             .y_label = "reading − line (mV)",
                             .width_px = 760,
                             .height_px = 300,
                             .x_min = x0,
                             .x_max = x1,
                             .zero_line = true}),
                plot::Chart({.title = "held-out readings less their own fit",
                             .x_label = kappa_label,
                             .y_label = "residual (mV)",
                             .width_px = 760,
                             .height_px = 260,
                             .x_min = x0,
                             .x_max = x1,
                             .y_min = ry0,
                             .y_max = ry1,
                             .zero_line = true})};
  int ci = 0;
  const double n_amps = double(plan.amps_mm.size());
  for (double a : plan.amps_mm) {
    const int ai = ci;
    const std::string colour = plot::Colour(ci++);
    // Residual dots of the amplitudes side by side about their κ (they would hide each other).
    const double dodge = 0.012 * (x1 - x0) / 2.0 * (double(ai) - (n_amps - 1) / 2.0);
    for (const SettingFit& sf : res.fits)
      if (sf.seed_type == type && sf.f_hz == f && sf.amp_mm == a) AddAmplitude(p, plan, res, sf, ref, colour, dodge);
  }
  p.curve.LegendNote("line: the fit chosen (calibration.csv)");
  p.curve.LegendNote("shaded: its " + band + " prediction band");
  p.curve.LegendNote("dots: held-out readings");
  p.dev.LegendNote("line and shading: the fit and its");
  p.dev.LegendNote(band + " prediction band, less the line");
  p.dev.LegendNote("dots: held-out readings, less the line");
  p.resid.LegendNote("outlines: each fit's " + band + " prediction");
  p.resid.LegendNote("band about zero");
  p.resid.LegendNote("dots: held-out reading − fit, spread");
  p.resid.LegendNote("apart in κ by amplitude to stay visible");
  const double lw = std::max({p.curve.NaturalLegendWidth(), p.dev.NaturalLegendWidth(), p.resid.NaturalLegendWidth()});
  for (plot::Chart* c : {&p.curve, &p.dev, &p.resid}) c->SetLegendWidth(lw);
  return plot::Stack({&p.curve, &p.dev, &p.resid});
}

// The off-grid section: the interpolation's kernel and leave-one-out figures,
// the adversarial settings with their errors, and a map of the error estimate.
// The off-grid section's text and tables.
std::string OffgridTables(const CalibrationPlan& plan, const CalibrationResult& res) {
  std::ostringstream md;
  md << "## Off grid: curve interpolation\n\n"
     << "Between calibrated settings `seedsim measure` interpolates the settings' own curves in the bed's "
        "coordinates: Γ = Aω²/g (through x = δ·asinh((Γ − 1)/δ), which resolves the flight onset at Γ = 1) and f, "
        "by kriging (a Matérn kernel; the kernel, δ and both length scales chosen by leave-one-out over the "
        "settings). The interpolation passes through every calibrated curve and gives its own error estimate (1 sd, "
        "rescaled so the leave-one-out residuals are one sd in RMS). The off-grid validation settings are chosen "
        "adversarially: the largest local maxima of that estimate on a "
     << plan.adversarial_mesh << " × " << plan.adversarial_mesh << " mesh over the calibrated f × A rectangle, at least "
     << G(plan.adversarial_spacing) << " of its side apart; each is read at the held-out repeats and every κ.\n\n"
     << "| seed | kernel ν | δ | ℓ_x | ℓ_f (Hz) | sd scale | leave-one-out RMS / max, % of reading |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n";
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t) {
    const CurveInterpolator& ip = res.interp[t];
    if (ip.empty()) continue;
    md << base::Format("| #%d | %.1f | %.3g | %.3g | %.3g | %.3g | %.3f / %.3f |\n", plan.seed_types[t], ip.nu,
                  ip.warp_delta, ip.len_x, ip.len_freq_hz, ip.sd_scale, ip.loo_rms_error_pct, ip.loo_max_error_pct);
  }
  md << "\nLeave-one-out includes the rectangle's edge and corner settings, which are then extrapolated; between "
        "settings the estimate is smaller.\n\n"
     << "| seed | f (Hz) | A (mm) | Γ | estimate (1 sd), % | interpolation max error, % | global model max error, % |\n"
        "|---|---:|---:|---:|---:|---:|---:|\n";
  for (const AdversarialSetting& a : res.adversarial) {
    md << base::Format("| #%d | %g | %g | %.3f | %.3f | %.3f | %.3f |\n", a.seed_type, a.f_hz, a.amp_mm, a.gamma,
                  a.estimate_pct, a.max_error_pct, a.global_max_error_pct);
  }
  md << "\nFixed off-grid settings (`calibration.offgrid_*`) and every reading's error are in `errors.csv` (model "
        "`interp` and `global`). The maps show the estimate (1 sd, % of reading, at the worst κ) over the calibrated "
        "rectangle on a log colour scale, with the calibrated settings (rings), the fixed off-grid settings (squares) "
        "and the adversarial settings (diamonds).\n\n";
  return md.str();
}

// The interpolation's error estimate on a mesh over the calibrated
// rectangle, per seed type, and the log colour scale its maps share.
struct EstimateMesh {
  int m = 41;
  std::vector<double> fv, av;             // Hz, mm
  std::vector<std::vector<double>> est;   // per seed type, % of reading, f-major
  double v_lo = 0, v_hi = 1;              // colour scale, %
};

EstimateMesh ComputeEstimateMesh(const CalibrationPlan& plan, const CalibrationResult& res) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  EstimateMesh mesh;
  const double f_lo = *std::min_element(plan.freqs_hz.begin(), plan.freqs_hz.end());
  const double f_hi = *std::max_element(plan.freqs_hz.begin(), plan.freqs_hz.end());
  const double a_lo = *std::min_element(plan.amps_mm.begin(), plan.amps_mm.end());
  const double a_hi = *std::max_element(plan.amps_mm.begin(), plan.amps_mm.end());
  // A mesh whose steps (f: 1/40, A: 1/40 of the rectangle's side) put every
  // calibrated setting of the default grid on a mesh point.
  const int m = mesh.m;
  std::vector<double>& fv = mesh.fv;
  std::vector<double>& av = mesh.av;
  for (int i = 0; i < m; ++i) {
    fv.push_back(f_lo + (f_hi - f_lo) * i / (m - 1));
    av.push_back(a_lo + (a_hi - a_lo) * i / (m - 1));
  }
  std::vector<std::vector<double>>& est = mesh.est;
  est.resize(plan.seed_types.size());
  double est_max = 0, est_min = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t) {
    const CurveInterpolator& ip = res.interp[t];
    if (ip.empty()) continue;
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) {
        est[t].push_back(ip.ErrorEstimatePct(fv[std::size_t(i)], av[std::size_t(j)], kappas));
        if (std::isfinite(est[t].back())) est_max = std::max(est_max, est[t].back());
        if (est[t].back() > 0) est_min = std::min(est_min, est[t].back());
      }
  }
  // A log colour scale shared by the seed types' maps (a linear scale left most
  // of the map pale): from a round value (1, 2 or 5 × 10^n) at or below the
  // smallest estimate, at most three decades down, to the decade above the largest.
  const double v_hi = mesh.v_hi = est_max > 0 ? std::pow(10.0, std::ceil(std::log10(est_max) - 1e-9)) : 1.0;
  double v_lo = v_hi * 1e-3;
  if (std::isfinite(est_min) && est_min > v_lo) {
    const double dec = std::pow(10.0, std::floor(std::log10(est_min) + 1e-9));
    v_lo = est_min >= 5 * dec ? 5 * dec : est_min >= 2 * dec ? 2 * dec : dec;
  }
  mesh.v_lo = v_lo;
  return mesh;
}

// Seed type t's estimate map (written into d), with the calibrated, fixed
// off-grid and adversarial settings marked; returns its markdown image line.
std::string EstimateMap(const CalibrationPlan& plan, const CalibrationResult& res, const EstimateMesh& mesh,
                        std::size_t t, const fs::path& d) {
  const int m = mesh.m;
  const std::vector<double>& fv = mesh.fv;
  const std::vector<double>& av = mesh.av;
  const std::vector<std::vector<double>>& est = mesh.est;
  const double v_lo = mesh.v_lo, v_hi = mesh.v_hi;
  const int type = plan.seed_types[t];
  plot::Heatmap map({.title = "interpolation error estimate (1 sd, worst κ), seed #" + std::to_string(type),
                     .x_label = "f (Hz)",
                     .y_label = "A (mm)",
                     .colour_label = "estimate (% of reading, log scale)",
                     .width_px = 680,
                     .height_px = 460,
                     .v_min = v_lo,
                     .v_max = v_hi,
                     .cell_format = "",
                     .numeric_axes = true,
                     .cell_gap_px = 0,
                     .log_colour = true},
                    fv, av);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) map.Set(std::size_t(i), std::size_t(j), est[t][std::size_t(i * m + j)]);
  plot::Heatmap::MarkSeries nodes{.label = "calibrated setting", .shape = "circle", .colour = "#000"};
  for (double f : plan.freqs_hz)
    for (double a : plan.amps_mm) nodes.x.push_back(f), nodes.y.push_back(a);
  map.Marks(nodes);
  plot::Heatmap::MarkSeries fixed{.label = "fixed off-grid setting", .shape = "square", .colour = "#2ca02c"};
  for (std::size_t k = 0; k < plan.offgrid_freqs_hz.size() && k < plan.offgrid_amps_mm.size(); ++k)
    fixed.x.push_back(plan.offgrid_freqs_hz[k]), fixed.y.push_back(plan.offgrid_amps_mm[k]);
  if (!fixed.x.empty()) map.Marks(fixed);
  plot::Heatmap::MarkSeries adv{.label = "adversarial setting", .shape = "diamond", .colour = "#1f77b4"};
  for (const AdversarialSetting& a : res.adversarial)
    if (a.seed_type == type) adv.x.push_back(a.f_hz), adv.y.push_back(a.amp_mm);
  if (!adv.x.empty()) map.Marks(adv);
  const std::string name = "interp_estimate_seed" + std::to_string(type) + ".svg";
  pipeline::WriteFileAtomically((d / name).string(), map.Svg());
  return "![" + name + "](" + name + ")\n";
}

// The off-grid section: the tables, and the estimate maps (written into d).
std::string OffgridSection(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::string md = OffgridTables(plan, res);
  const EstimateMesh mesh = ComputeEstimateMesh(plan, res);
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t)
    if (!res.interp[t].empty()) md += EstimateMap(plan, res, mesh, t, d);
  return md + "\n";
}

// Reading scatter against averaging time for one seed type (log–log): small
// multiples, one panel per amplitude on shared axes, one line per frequency
// (colour), the budget as a dotted line and a dot where a setting that needs
// more than one cycle meets it. Settings entirely below the chart (no flight)
// are still listed in their panel's legend.
std::string AveragingPlot(const CalibrationPlan& plan, const CalibrationResult& res, int type) {
  constexpr double kYMinPct = 1e-3;  // lines below this (settings without flight) are left off
  const double budget_pct = res.scatter_budget_rel * 100.0;
  double t_max = 10.0, y_max = budget_pct * 3;
  for (const SettingAveraging& sa : res.averaging)
    if (sa.seed_type == type) {
      t_max = std::max(t_max, 3.0 * sa.seconds_for_budget);
      y_max = std::max(y_max, sa.RelativeScatter(1) * 100.0);
    }
  t_max = std::pow(10.0, std::ceil(std::log10(t_max)));
  const double t_min = 0.05;
  std::vector<std::unique_ptr<plot::Chart>> panels;
  for (double a : plan.amps_mm) {
    auto c = std::make_unique<plot::Chart>(plot::Chart::Options{
        .title = "A = " + G(a) + " mm",
        .x_label = "averaging time (s)",
        .y_label = "scatter, 1 σ (% of seed signal)",
        .width_px = 560,
        .height_px = 340,
        .log_x = true,
        .log_y = true,
        .x_min = t_min,
        .x_max = t_max,
        .y_min = kYMinPct,
        .y_max = std::pow(10.0, std::ceil(std::log10(y_max)))});
    c->Line({"budget " + G(budget_pct) + " %", {t_min, t_max}, {budget_pct, budget_pct}, "#000000", 1.2, "1,3"});
    c->Points({"budget met (fewest cycles)", {}, {}, "#555555", 3.0, ""});  // legend entry for the dots below
    bool any_below = false;
    for (std::size_t fi = 0; fi < plan.freqs_hz.size(); ++fi)
      for (const SettingAveraging& sa : res.averaging) {
        if (sa.seed_type != type || sa.f_hz != plan.freqs_hz[fi] || sa.amp_mm != a) continue;
        std::vector<double> x, y;
        int last = 0;
        for (int i = 0; i <= 80; ++i) {
          const int n = int(std::lround(std::pow(10.0, std::log10(t_max * sa.f_hz) * i / 80.0)));
          if (n <= last || n / sa.f_hz < t_min) continue;
          last = n;
          const double sc = sa.RelativeScatter(n) * 100.0;
          if (sc < kYMinPct) break;
          x.push_back(n / sa.f_hz);
          y.push_back(sc);
        }
        const std::string colour = plot::Colour(int(fi));
        const std::string label = base::Format("%g Hz (Γ %.2f)%s", sa.f_hz, sa.gamma, x.empty() ? " *" : "");
        any_below = any_below || x.empty();
        c->Line({label, x, y, colour, 1.6, ""});
        if (sa.cycles_for_budget > 1)  // a setting within the budget at one cycle: no dot at the line's start
          c->Points({"", {sa.seconds_for_budget}, {sa.RelativeScatter(sa.cycles_for_budget) * 100.0}, colour, 3.2, ""});
      }
    if (any_below) c->LegendNote("* below 0.001 % (no flight)");
    panels.push_back(std::move(c));
  }
  double lw = 0;
  for (const auto& c : panels) lw = std::max(lw, c->NaturalLegendWidth());
  std::vector<const plot::Chart*> ptrs;
  for (const auto& c : panels) {
    c->SetLegendWidth(lw);
    ptrs.push_back(c.get());
  }
  return plot::Grid(ptrs, 2, "reading scatter against averaging time, seed #" + std::to_string(type));
}

// The averaging section: per setting, how long a reading must average to meet
// the scatter budget, as a table and a plot per seed type.
std::string AveragingSection(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::ostringstream md;
  const double budget_pct = res.scatter_budget_rel * 100.0;
  md << "## Averaging time\n\n"
     << "A reading scatters from one averaging window to the next because the bed delivers its momentum unevenly "
        "from cycle to cycle. Per setting and κ, pilot force records (the "
     << (plan.base.force_model == "full" && plan.base.averaging != "auto" ? "reduced model standing in for the full DEM"
                                                                           : plan.base.force_model + " model")
     << (plan.base.force_model == "full" && plan.base.averaging == "auto"
             ? ""
             : ", with the bed's fluctuation fitted to the full DEM: the impact's width scatter and the momentum "
               "carried across cycles as irregular landings")
     << ", " << plan.base.scatter_pilot_cycles << " cycles at each repeat's force seed) give one cycle's relative scatter "
        "of the depth of the chain-filtered force's trough below the cycle's mean force (what the envelope detector "
        "holds) and its lag-one correlation ρ (pooled over the repeats); an n-cycle reading "
        "then scatters by s(n) = σ₁·√(v(n)/n), v(n) the AR(1) variance factor (`libsim/analysis/scatter.h`), as a "
        "fraction of the seed signal (the reading above the empty tray), which is also its relative error in κ. The "
        "table gives, at the κ that needs the longest averaging, the fewest cycles and the time a real instrument "
        "must average to stay within the budget of "
     << G(budget_pct) << " % (1 σ, `circuit.scatter_budget_rel`); this calibration's readings averaged "
     << (plan.base.averaging == "auto" ? "the cycles `circuit.averaging = \"auto\"` chose (last column)"
                                      : std::to_string(plan.base.average_cycles) + " cycles (`circuit.average_cycles`)")
     << ". Per-setting figures are in `averaging.csv`.\n\n"
     << "| seed | f (Hz) | A (mm) | Γ | worst κ (g/cm²) | cycle scatter, % | lag-1 ρ | scatter at "
     << plan.base.average_cycles << " cycles, % | cycles for budget | seconds for budget | cycles over κ | readings averaged |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  double worst_s = 0;
  const SettingAveraging* worst = nullptr;
  for (const SettingAveraging& sa : res.averaging) {
    md << base::Format("| #%d | %g | %g | %.2f | %g | %.3g | %.2f | %.3g | %d | %.3g | %d–%d | %d–%d |\n",
                  sa.seed_type, sa.f_hz, sa.amp_mm, sa.gamma, sa.kappa_g_cm2, sa.cycle_scatter_rel * 100.0,
                  std::fabs(sa.lag1_correlation) < 0.005 ? 0.0 : sa.lag1_correlation,  // no "-0.00"
                  sa.fixed_scatter_rel * 100.0, sa.cycles_for_budget, sa.seconds_for_budget,
                  sa.min_cycles_for_budget, sa.cycles_for_budget, sa.readings_cycles_min, sa.readings_cycles_max);
    if (!worst || sa.seconds_for_budget > worst_s) {
      worst = &sa;
      worst_s = sa.seconds_for_budget;
    }
  }
  if (worst) {
    md << base::Format("\nThe longest averaging is needed at seed #%d, %g Hz, %g mm (Γ %.2f): %d cycles, %.3g s. A reading "
                  "averaged for less scatters by more than the budget; `circuit.averaging = \"auto\"` picks these "
                  "cycles per reading.\n\n",
                  worst->seed_type, worst->f_hz, worst->amp_mm, worst->gamma, worst->cycles_for_budget,
                  worst->seconds_for_budget);
  }
  md << "Scatter (1 σ, % of the seed signal) against averaging time, one panel per amplitude on shared axes, one "
        "line per frequency; dots: where a setting that needs more than one cycle meets the budget (its cycles for "
        "budget); dotted black: the budget. Settings whose scatter is below 0.001 % (no flight) are listed in their "
        "panel's legend (*) and drawn nowhere.\n\n";
  for (int type : plan.seed_types) {
    const std::string name = "averaging_seed" + std::to_string(type) + ".svg";
    pipeline::WriteFileAtomically((d / name).string(), AveragingPlot(plan, res, type));
    md << "![" << name << "](" << name << ")\n";
  }
  md << "\n";
  return md.str();
}

// --- The CSV tables (units in every header) ----------------------------------

void WriteCalibrationCsv(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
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
  pipeline::WriteFileAtomically((d / "calibration.csv").string(), s.str());
}

void WriteGlobalCsv(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::ostringstream s;
  s << "seed_type,kappa_power,basis,coef_v,residual_sd_v\n";
  const char* basis[] = {"1", "u", "v", "u^2", "u*v", "v^2"};
  for (std::size_t t = 0; t < plan.seed_types.size(); ++t)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 6; ++i)
        s << plan.seed_types[t] << "," << j << "," << basis[i] << "," << G(res.global[t].coef[std::size_t(j * 6 + i)])
          << "," << G(res.global[t].residual_sd) << "\n";
  pipeline::WriteFileAtomically((d / "global.csv").string(), s.str());
}

// interpolation.csv: the curve interpolation's hyperparameters per seed type
// (its nodes are the seed type's curves in calibration.csv), one row per κ node.
void WriteInterpolationCsv(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::ostringstream s;
  s << "seed_type,kappa_node_g_cm2,kernel_nu,warp_delta,len_x,len_freq_hz,sd_scale,mean_v,process_sd_v,"
       "loo_rms_error_pct,loo_max_error_pct\n";
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t) {
    const CurveInterpolator& ip = res.interp[t];
    if (ip.empty()) continue;
    for (std::size_t j = 0; j < 3; ++j)
      s << plan.seed_types[t] << "," << G(ip.kappa_nodes[j]) << "," << G(ip.nu) << "," << G(ip.warp_delta) << ","
        << G(ip.len_x) << "," << G(ip.len_freq_hz) << "," << G(ip.sd_scale) << "," << G(ip.mean_v[j]) << ","
        << G(ip.process_sd_v[j]) << "," << G(ip.loo_rms_error_pct) << "," << G(ip.loo_max_error_pct) << "\n";
  }
  pipeline::WriteFileAtomically((d / "interpolation.csv").string(), s.str());
}

void WriteErrorsCsv(const CalibrationResult& res, const fs::path& d) {
  std::ostringstream s;
  s << "seed_type,freq_hz,amp_mm,sma_g_cm2,repeat,offgrid,reading_v,sma_estimate_g_cm2,error_pct,error_fs_pct,model,"
       "adversarial,sma_bed_g_cm2\n";
  for (const PointError& e : res.errors)
    s << e.reading.seed_type << "," << G(e.reading.f_hz) << "," << G(e.reading.amp_mm) << "," << G(e.reading.kappa)
      << "," << e.reading.repeat << "," << (e.reading.offgrid ? 1 : 0) << "," << G(e.reading.reading_v) << ","
      << G(e.kappa_hat) << "," << G(e.error_pct) << "," << G(e.error_fs_pct) << "," << e.model << ","
      << (e.reading.adversarial ? 1 : 0) << "," << G(e.reading.TrueKappa()) << "\n";
  pipeline::WriteFileAtomically((d / "errors.csv").string(), s.str());
}

void WriteReadingsCsv(const CalibrationResult& res, const fs::path& d) {
  std::ostringstream r;
  r << "seed_type,freq_hz,amp_mm,sma_g_cm2,repeat,offgrid,force_seed,noise_seed,reading_v,settled,adversarial,"
       "sma_bed_g_cm2,reading_path\n";
  for (const Reading& x : res.readings)
    r << x.seed_type << "," << G(x.f_hz) << "," << G(x.amp_mm) << "," << G(x.kappa) << "," << x.repeat << ","
      << (x.offgrid ? 1 : 0) << "," << x.force_seed << "," << x.noise_seed << "," << G(x.reading_v) << ","
      << (x.settled ? 1 : 0) << "," << (x.adversarial ? 1 : 0) << "," << G(x.TrueKappa()) << "," << x.reading_path
      << "\n";
  pipeline::WriteFileAtomically((d / "readings.csv").string(), r.str());
}

// averaging.csv: how long a reading must average per setting (AveragingSection).
void WriteAveragingCsv(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::ostringstream s;
  s << "seed_type,freq_hz,amp_mm,gamma,sma_g_cm2,pilot_records,pilot_cycles,cycle_scatter_rel,lag1_correlation,"
       "fixed_average_cycles,fixed_scatter_rel,scatter_budget_rel,cycles_for_budget,average_s_for_budget,"
       "min_cycles_for_budget,readings_average_cycles_min,readings_average_cycles_max\n";
  for (const SettingAveraging& a : res.averaging)
    s << a.seed_type << "," << G(a.f_hz) << "," << G(a.amp_mm) << "," << G(a.gamma) << "," << G(a.kappa_g_cm2) << ","
      << a.pilot_records << "," << a.pilot_cycles << "," << G(a.cycle_scatter_rel) << "," << G(a.lag1_correlation)
      << "," << plan.base.average_cycles << "," << G(a.fixed_scatter_rel) << "," << G(res.scatter_budget_rel) << ","
      << a.cycles_for_budget << "," << G(a.seconds_for_budget) << "," << a.min_cycles_for_budget << ","
      << a.readings_cycles_min << "," << a.readings_cycles_max << "\n";
  pipeline::WriteFileAtomically((d / "averaging.csv").string(), s.str());
}

// --- Figures shared by summary.json and report.md ------------------------------

struct Figures {
  const SettingFit* worst = nullptr;  // the setting with the largest max error
  bool have_interp = false;           // some seed type has a curve interpolation
  int unsettled = 0, outside = 0;     // readings unsettled / outside the force model's validated range
  std::map<std::string, int> by_path;  // how the readings were computed (split, or shooting where it fell back)
};

Figures CountFigures(const CalibrationPlan& plan, const CalibrationResult& res) {
  Figures fig;
  for (const SettingFit& f : res.fits)
    if (!fig.worst || f.max_error_pct > fig.worst->max_error_pct) fig.worst = &f;
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t)
    fig.have_interp = fig.have_interp || !res.interp[t].empty();
  for (const Reading& r : res.readings) {
    fig.unsettled += !r.settled;
    fig.outside += !r.force_in_validated_range;
    ++fig.by_path[r.reading_path.empty() ? "unknown" : r.reading_path];
  }
  return fig;
}

// --- summary.json (the only output with wall time, worker count and versions) --

nlohmann::json PerSettingJson(const CalibrationResult& res) {
  nlohmann::json per_setting = nlohmann::json::array();
  for (const SettingFit& f : res.fits)
    per_setting.push_back({{"seed_type", f.seed_type}, {"freq_hz", f.f_hz}, {"amp_mm", f.amp_mm},
                           {"model_degree", f.model.chosen_degree}, {"max_error_pct", f.max_error_pct},
                           {"rms_error_pct", f.rms_error_pct}, {"max_error_fs_pct", f.max_error_fs_pct}});
  return per_setting;
}

nlohmann::json InterpolationJson(const CalibrationPlan& plan, const CalibrationResult& res) {
  nlohmann::json interp_json = nlohmann::json::array();
  for (std::size_t t = 0; t < plan.seed_types.size() && t < res.interp.size(); ++t) {
    const CurveInterpolator& ip = res.interp[t];
    if (ip.empty()) continue;
    interp_json.push_back({{"seed_type", plan.seed_types[t]}, {"kernel_nu", ip.nu}, {"warp_delta", ip.warp_delta},
                           {"len_x", ip.len_x}, {"len_freq_hz", ip.len_freq_hz}, {"sd_scale", ip.sd_scale},
                           {"loo_rms_error_pct", ip.loo_rms_error_pct}, {"loo_max_error_pct", ip.loo_max_error_pct}});
  }
  return interp_json;
}

nlohmann::json AdversarialJson(const CalibrationResult& res) {
  nlohmann::json adversarial = nlohmann::json::array();
  for (const AdversarialSetting& a : res.adversarial)
    adversarial.push_back({{"seed_type", a.seed_type}, {"freq_hz", a.f_hz}, {"amp_mm", a.amp_mm}, {"gamma", a.gamma},
                           {"estimate_pct", a.estimate_pct}, {"max_error_pct", a.max_error_pct},
                           {"global_max_error_pct", a.global_max_error_pct}});
  return adversarial;
}

nlohmann::json AveragingJson(const CalibrationPlan& plan, const CalibrationResult& res) {
  nlohmann::json averaging_json = {{"mode", plan.base.averaging},
                                   {"scatter_budget_rel", res.scatter_budget_rel},
                                   {"per_setting", nlohmann::json::array()}};
  for (const SettingAveraging& a : res.averaging)
    averaging_json["per_setting"].push_back(
        {{"seed_type", a.seed_type}, {"freq_hz", a.f_hz}, {"amp_mm", a.amp_mm}, {"gamma", a.gamma},
         {"sma_g_cm2", a.kappa_g_cm2}, {"cycle_scatter_rel", a.cycle_scatter_rel},
         {"lag1_correlation", a.lag1_correlation}, {"cycles_for_budget", a.cycles_for_budget},
         {"average_s_for_budget", a.seconds_for_budget}});
  return averaging_json;
}

void WriteSummaryJson(const CalibrationPlan& plan, const CalibrationResult& res, const Figures& fig,
                      const fs::path& d) {
  const SettingFit* worst = fig.worst;
  nlohmann::json summary = {
      {"max_error_pct", res.max_error_pct},
      {"rms_error_pct", res.rms_error_pct},
      {"max_error_fs_pct", res.max_error_fs_pct},
      {"rms_error_fs_pct", res.rms_error_fs_pct},
      {"error_definition", kErrorDefinition},
      {"offgrid_max_error_pct", res.offgrid_max_error_pct},
      {"offgrid_rms_error_pct", res.offgrid_rms_error_pct},
      {"global_model_max_error_pct_on_grid", res.global_max_error_pct},
      {"global_offgrid_max_error_pct", res.global_offgrid_max_error_pct},
      {"global_offgrid_rms_error_pct", res.global_offgrid_rms_error_pct},
      {"offgrid_model", fig.have_interp ? "interp" : "global"},
      {"adversarial_max_error_pct", res.adversarial_max_error_pct},
      {"adversarial_settings", AdversarialJson(res)},
      {"interpolation", InterpolationJson(plan, res)},
      {"gate_error_pct", res.gate_error_pct},
      {"averaging", AveragingJson(plan, res)},
      {"worst_setting", worst ? nlohmann::json{{"seed_type", worst->seed_type}, {"freq_hz", worst->f_hz},
                                               {"amp_mm", worst->amp_mm}, {"max_error_pct", worst->max_error_pct}}
                              : nlohmann::json()},
      {"per_setting", PerSettingJson(res)},
      {"grid", {{"seed_types", plan.seed_types}, {"freqs_hz", plan.freqs_hz}, {"amps_mm", plan.amps_mm},
                {"sma_g_cm2", plan.base.sma_g_cm2}, {"repeats", plan.repeats}, {"fit_repeats", plan.fit_repeats},
                {"offgrid_freqs_hz", plan.offgrid_freqs_hz}, {"offgrid_amps_mm", plan.offgrid_amps_mm}}},
      {"seeds", {{"master_seed", plan.master_seed},
                 {"rule", "force and noise seeds of reading i derive from (master_seed, i); all listed in readings.csv"}}},
      {"force_model", plan.base.force_model},
      {"readings", res.readings.size()},
      {"unsettled_readings", fig.unsettled},
      {"readings_by_path", fig.by_path},
      {"readings_outside_force_model_validated_range", fig.outside},
      {"wall_s", res.wall_s},
      {"jobs", res.jobs},
      {"seedsim_version", kVersion},
      {"git_commit", GitCommit()},
      {"ngspice_version", spice::NgspiceVersion()}};
  pipeline::WriteFileAtomically((d / "summary.json").string(), summary.dump(2) + "\n");
}

// --- report.md: results only (nothing that depends on the machine or the run's timing)

// The title, the error definition and the first table.
std::string HeadlineSection(const CalibrationPlan& plan, const CalibrationResult& res, const Figures& fig) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  const double kmax = *std::max_element(kappas.begin(), kappas.end());
  std::ostringstream md;
  md << "# Calibration report\n\n"
     << "Scene: `" << plan.base.path << "`, force model `" << plan.base.force_model << "`, " << res.readings.size()
     << " readings (" << plan.repeats << " repeats per point; repeats 0.." << plan.fit_repeats - 1
     << " fit, the rest held out). Wall time, worker count and versions are in `summary.json`.\n\n"
     << "**Measurement error** (our definition; the paper gives none): " << kErrorDefinition << ".\n\n"
     << (plan.base.force_model == "reduced" && plan.base.averaging != "auto"
             ? "With the reduced force model and fixed averaging, each reading is that of the bed's *expected* force: "
               "the bed's fluctuation from cycle to cycle (the impact's width scatter and the momentum carried across "
               "cycles as irregular landings, both fitted to the full DEM) is left out of the readings, so these "
               "errors are those of the curves, the chain and the sensor noise. What the fluctuation adds, and how "
               "long an instrument must average to keep it small, is in [Averaging time](#averaging-time).\n\n"
             : "")
     << "| figure | value |\n|---|---:|\n"
     << "| headline: max error, % of reading (held-out repeats, on grid) | " << Pct(res.max_error_pct) << " |\n"
     << "| RMS error, % of reading | " << Pct(res.rms_error_pct) << " |\n"
     << "| max error, % of full scale (" << G(kmax) << " g/cm²) | " << Pct(res.max_error_fs_pct) << " |\n"
     << "| global (f, A) model: max error on grid, % of reading | " << Pct(res.global_max_error_pct) << " |\n"
     << "| off-grid settings (fixed and adversarial), " << (fig.have_interp ? "curve interpolation" : "global model")
     << ": max / RMS, % of reading | " << Pct(res.offgrid_max_error_pct) << " / " << Pct(res.offgrid_rms_error_pct)
     << " |\n"
     << "| global model at the same off-grid settings: max / RMS, % of reading | "
     << Pct(res.global_offgrid_max_error_pct) << " / " << Pct(res.global_offgrid_rms_error_pct) << " |\n"
     << "| worst adversarial setting, % of reading | " << Pct(res.adversarial_max_error_pct) << " |\n"
     << "| gate figure (larger of the headline and the off-grid max), % of reading | " << Pct(res.gate_error_pct)
     << " |\n";
  if (fig.worst)
    md << "| worst setting | seed #" << fig.worst->seed_type << ", " << G(fig.worst->f_hz) << " Hz, "
       << G(fig.worst->amp_mm) << " mm: " << Pct(fig.worst->max_error_pct) << " % |\n";
  md << "| unsettled readings | " << fig.unsettled << " |\n";
  std::string paths;
  for (const auto& [path, n] : fig.by_path) paths += (paths.empty() ? "" : ", ") + std::to_string(n) + " " + path;
  md << "| readings by circuit path (circuit.reading_method; split falls back to shooting by itself) | " << paths
     << " |\n";
  md << "| readings outside the force model's validated range | " << fig.outside << " of " << res.readings.size()
     << " |\n\n";
  return md.str();
}

// The truth: the bed's actual mass per area, against the requested κ.
std::string TrueKappaSection(const CalibrationPlan& plan, const CalibrationResult& res) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  std::ostringstream md;
  md << "## The true κ: whole seeds\n\nThe simulated bed holds whole seeds, so its mass per area differs from the "
        "requested κ by the rounding to a whole number of seeds in the model's patch. Curves are fitted, and "
        "errors taken, against the bed's actual mass per area (what a scale would weigh; column `sma_bed_g_cm2` "
        "of `readings.csv` and `errors.csv`), not against the requested value. Requested → actual, "
        "g/cm² (difference, %):\n\n| seed |";
  for (double k : kappas) md << " " << G(k) << " |";
  md << "\n|---|";
  for (std::size_t i = 0; i < kappas.size(); ++i) md << "---:|";
  md << "\n";
  for (int type : plan.seed_types) {
    md << "| #" << type << " |";
    for (double k : kappas) {
      double bed = 0;
      for (const Reading& r : res.readings)
        if (r.seed_type == type && r.kappa == k && r.kappa_bed > 0) {
          bed = r.kappa_bed;
          break;
        }
      md << (bed > 0 ? base::Format(" %.4f (%+.2f) |", bed, (bed - k) / k * 100.0) : std::string(" – |"));
    }
    md << "\n";
  }
  md << "\n";
  return md.str();
}

// The curve plots (written into d) and their section.
std::string CurvesSection(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  const std::vector<double>& kappas = plan.base.sma_g_cm2;
  const double kmin = *std::min_element(kappas.begin(), kappas.end());
  const double kmax = *std::max_element(kappas.begin(), kappas.end());
  std::ostringstream md;
  md << "## Calibration curves\n\nPer seed type and f, one colour per amplitude. Top: reading (V) against κ "
        "(g/cm²), the chosen fit as a line, its "
     << G(plan.band_level * 100) << " % prediction band shaded, held-out readings as dots. Middle: the same less "
        "one straight line (through the amplitudes' mean fit at the smallest and largest κ), in mV, where the "
        "amplitudes' curves and their curvature come apart. Bottom: the held-out readings' residuals from their own "
        "fit (mV), each fit's band as outlines around zero, the amplitudes' dots side by side in κ. Chosen model "
        "per setting in `calibration.csv`.\n\n";
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz) {
      const std::string name = "curve_seed" + std::to_string(type) + "_f" + G(f) + ".svg";
      pipeline::WriteFileAtomically((d / name).string(), CurvePlot(plan, res, type, f, kmin, kmax));
      md << "![" << name << "](" << name << ")\n";
    }
  return md.str();
}

// One seed type's error map: its table and its heat map (written into d).
std::string ErrorMap(const CalibrationPlan& plan, const CalibrationResult& res, int type, std::optional<double> v_max,
                     const fs::path& d) {
  std::ostringstream md;
  plot::Heatmap map({.title = "max |error| (% of reading), seed #" + std::to_string(type),
                     .x_label = "f (Hz)",
                     .y_label = "A (mm)",
                     .colour_label = "max |error| (% of reading)",
                     .v_min = 0.0,
                     .v_max = v_max},
                    plan.freqs_hz, plan.amps_mm);
  md << "| seed #" << type << " | ";
  for (double a : plan.amps_mm) md << "A = " << G(a) << " mm | ";
  md << "\n|---|";
  for (std::size_t i = 0; i < plan.amps_mm.size(); ++i) md << "---:|";
  md << "\n";
  for (std::size_t i = 0; i < plan.freqs_hz.size(); ++i) {
    const double f = plan.freqs_hz[i];
    md << "| " << G(f) << " Hz | ";
    for (std::size_t j = 0; j < plan.amps_mm.size(); ++j)
      for (const SettingFit& sf : res.fits)
        if (sf.seed_type == type && sf.f_hz == f && sf.amp_mm == plan.amps_mm[j]) {
          map.Set(i, j, sf.max_error_pct);
          md << base::FormatFixed(sf.max_error_pct, 2) << " | ";
        }
    md << "\n";
  }
  const std::string name = "error_map_seed" + std::to_string(type) + ".svg";
  pipeline::WriteFileAtomically((d / name).string(), map.Svg());
  md << "\n![" << name << "](" << name << ")\n\n";
  return md.str();
}

// Error map over f × A per seed type, one colour scale for every seed type's
// map, so colours compare across maps.
std::string ErrorMapSection(const CalibrationPlan& plan, const CalibrationResult& res, const fs::path& d) {
  std::string md = "\n## Error map\n\nMax |error| (% of reading) per setting, held-out repeats.\n\n";
  double map_max = 0;
  for (const SettingFit& sf : res.fits) map_max = std::max(map_max, sf.max_error_pct);
  std::optional<double> v_max;
  if (map_max > 0) {
    double lo = 0, hi = map_max;
    plot::NiceRange(&lo, &hi);
    v_max = hi;
  }
  for (int type : plan.seed_types) md += ErrorMap(plan, res, type, v_max, d);
  return md;
}

constexpr const char* kValidationSection =
    "## End-to-end validation with the full DEM\n\nThese tables come from readings driven by the reduced "
    "force model. Readings driven by the full DEM at held-out settings, inverted through the committed tables "
    "(`seedsim measure --force-model full`), are the ctest `fidelity_test` (label `fidelity`, in CI; its table "
    "is committed in `reports/fidelity/fidelity.md`) and `fidelity_long_test` (label `fidelity_long`, Γ "
    "0.98–3.4, three seeds, 8- and 32-cycle averages, hours of DEM; run locally).\n\n";

constexpr const char* kFilesSection =
    "## Files\n\n`calibration.csv` (coefficients, bands, chosen model per setting), `global.csv` (global model "
    "over f and A), `interpolation.csv` (the curve interpolation's kernel per seed type), `errors.csv` (every "
    "held-out and off-grid point), `readings.csv` (every reading with its seeds), `averaging.csv` (the averaging "
    "time per setting), `summary.json` (the figures above, wall time, worker count, versions).\n";

}  // namespace

void WriteCalibrationOutputs(const CalibrationPlan& plan, const CalibrationResult& res, const std::string& dir) {
  const fs::path d(dir);
  WriteCalibrationCsv(plan, res, d);
  WriteGlobalCsv(plan, res, d);
  WriteInterpolationCsv(plan, res, d);
  WriteErrorsCsv(res, d);
  WriteReadingsCsv(res, d);
  WriteAveragingCsv(plan, res, d);
  const Figures fig = CountFigures(plan, res);
  WriteSummaryJson(plan, res, fig, d);
  std::string md = HeadlineSection(plan, res, fig) + TrueKappaSection(plan, res) + CurvesSection(plan, res, d) +
                   ErrorMapSection(plan, res, d);
  if (fig.have_interp) md += OffgridSection(plan, res, d);
  if (!res.averaging.empty()) md += AveragingSection(plan, res, d);
  md += kValidationSection;
  md += kFilesSection;
  pipeline::WriteFileAtomically((d / "report.md").string(), md);
}

}  // namespace seedsim::calibration
