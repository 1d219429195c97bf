#include "montecarlo/result_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "plot/svg_chart.h"

namespace seedsim::montecarlo {

namespace {

constexpr const char* kBlue = "#1f77b4";
constexpr const char* kRed = "#d62728";
constexpr double kPanelWidth = 760, kLegendWidth = 210;

std::string F(const char* fmt, double v) {
  char b[64];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

// A round step (1, 2 or 5 × 10^n) of at least `raw`.
double RoundUp(double raw) {
  if (!(raw > 0)) return 1.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw * (1 - 1e-9)) return m * mag;
  return 10 * mag;
}

// The x axis of one mode: to the largest error, and to the spec when it lies
// within reach (else the spec is named in the legend, off the axis).
struct ErrorAxis {
  double hi = 1;
  bool spec_on_axis = true;
};
ErrorAxis AxisFor(const std::vector<double>& worst, double spec) {
  const double mx = worst.empty() ? spec : *std::max_element(worst.begin(), worst.end());
  ErrorAxis a;
  a.spec_on_axis = spec <= 4 * std::max(mx, 1e-12);
  double lo = 0, hi = 1.05 * (a.spec_on_axis ? std::max(mx, spec) : mx);
  plot::NiceRange(&lo, &hi, 6);
  a.hi = hi;
  return a;
}

std::string SpecLabel(double spec) { return "spec " + F("%.3g", spec) + " %"; }

// Marks the spec on a panel: a dashed red line, or a legend note when the
// spec lies far right of every instrument.
void MarkSpec(plot::Chart& c, const ErrorAxis& a, double spec, double y_top) {
  if (a.spec_on_axis) c.Line({SpecLabel(spec), {spec, spec}, {0, y_top}, kRed, 1.6, "5,4"});
  else c.LegendNote(SpecLabel(spec) + ": right of this axis");
}

plot::Chart HistogramPanel(const YieldStats& st, double spec) {
  const ErrorAxis a = AxisFor(st.worst, spec);
  const double mx = st.worst.empty() ? a.hi : *std::max_element(st.worst.begin(), st.worst.end());
  const double bin = RoundUp(std::max(mx, a.hi / 40) / 35);  // about 35 bins over the data, at most 80 on the axis
  const int bins = std::max(1, int(std::ceil(a.hi / bin - 1e-9)));
  std::vector<double> at, count(std::size_t(bins), 0.0);
  for (int i = 0; i < bins; ++i) at.push_back((i + 0.5) * bin);
  for (double x : st.worst) count[std::size_t(std::clamp(int(x / bin), 0, bins - 1))] += 1;
  // Whole counts on the axis: at least 0..5.
  double y0 = 0, y1 = std::max(5.0, 1.05 * *std::max_element(count.begin(), count.end()));
  plot::NiceRange(&y0, &y1, 5);
  plot::Chart c({.title = "Worst error per instrument, " + st.mode + " calibration",
                 .x_label = "instrument's worst |κ̂ − κ| / κ over the validation points (%)",
                 .y_label = "instruments per " + F("%g", bin) + " % bin",
                 .width_px = kPanelWidth,
                 .height_px = 300,
                 .x_min = 0.0,
                 .x_max = a.hi,
                 .y_min = 0.0,
                 .y_max = y1,
                 .legend_width_px = kLegendWidth});
  const std::uint64_t failed = st.evaluated - std::min<std::uint64_t>(st.evaluated, st.worst.size());
  c.Bars({.label = std::to_string(st.worst.size()) + " instruments" + (failed ? " (" + std::to_string(failed) + " failed)" : ""),
          .at = at, .value = count, .thickness = bin,
          .colour = kBlue});
  MarkSpec(c, a, spec, y1);
  c.LegendNote("yield at spec " + F("%.1f", st.yield_pct) + " %");
  c.LegendNote("95 % interval [" + F("%.1f", 100 * st.ci.lo) + ", " + F("%.1f", 100 * st.ci.hi) + "] %");
  return c;
}

plot::Chart YieldPanel(const YieldStats& st, double spec) {
  const ErrorAxis a = AxisFor(st.worst, spec);
  std::vector<double> sorted = st.worst;
  std::sort(sorted.begin(), sorted.end());
  const double n = double(std::max<std::uint64_t>(1, st.evaluated));
  // The empirical CDF as steps; the Wilson band at each step.
  std::vector<double> x{0.0}, y{0.0}, lo{0.0}, hi{100 * Wilson(0, st.evaluated).hi};
  for (std::size_t i = 0; i < sorted.size(); ++i) {
    const WilsonInterval before = Wilson(i, st.evaluated), after = Wilson(i + 1, st.evaluated);
    x.insert(x.end(), {sorted[i], sorted[i]});
    y.insert(y.end(), {100 * double(i) / n, 100 * double(i + 1) / n});
    lo.insert(lo.end(), {100 * before.lo, 100 * after.lo});
    hi.insert(hi.end(), {100 * before.hi, 100 * after.hi});
  }
  x.push_back(a.hi), y.push_back(y.back()), lo.push_back(lo.back()), hi.push_back(hi.back());
  plot::Chart c({.title = "Yield against spec, " + st.mode + " calibration",
                 .x_label = "spec: worst |κ̂ − κ| / κ allowed (%)",
                 .y_label = "instruments within spec (%)",
                 .width_px = kPanelWidth,
                 .height_px = 300,
                 .x_min = 0.0,
                 .x_max = a.hi,
                 .y_min = 0.0,
                 .y_max = 100.0,
                 .legend_width_px = kLegendWidth});
  c.Band({x, lo, hi, kBlue, "95 % interval (Wilson)"});
  c.Line({"yield, " + std::to_string(st.evaluated) + " samples", x, y, kBlue});
  MarkSpec(c, a, spec, 100);
  if (a.spec_on_axis) c.Points({"yield at spec " + F("%.1f", st.yield_pct) + " %", {spec}, {st.yield_pct}, kRed, 3.5});
  else c.LegendNote("yield at spec " + F("%.1f", st.yield_pct) + " %");
  return c;
}

}  // namespace

std::string HistogramSvg(const std::vector<YieldStats>& modes, double spec_pct) {
  std::vector<plot::Chart> panels;
  for (const YieldStats& st : modes) panels.push_back(HistogramPanel(st, spec_pct));
  std::vector<const plot::Chart*> p;
  for (const plot::Chart& c : panels) p.push_back(&c);
  return plot::Stack(p);
}

std::string YieldVsSpecSvg(const std::vector<YieldStats>& modes, double spec_pct) {
  std::vector<plot::Chart> panels;
  for (const YieldStats& st : modes) panels.push_back(YieldPanel(st, spec_pct));
  std::vector<const plot::Chart*> p;
  for (const plot::Chart& c : panels) p.push_back(&c);
  return plot::Stack(p);
}

std::string TornadoSvg(const TornadoChart& t) {
  std::vector<std::pair<std::string, double>> rows = t.rows;
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return std::fabs(a.second) > std::fabs(b.second); });
  const std::size_t n = std::min(rows.size(), t.max_rows);
  rows.resize(n);
  std::reverse(rows.begin(), rows.end());  // the largest at the top (row n - 1)
  std::vector<std::string> labels;
  plot::BarSeries grows{.label = "error grows with the input", .colour = kRed, .horizontal = true};
  plot::BarSeries falls{.label = "error falls as the input grows", .colour = kBlue, .horizontal = true};
  double m = std::max(t.noise_floor, 1e-12) * 100;
  for (std::size_t k = 0; k < n; ++k) {
    labels.push_back(rows[k].first);
    plot::BarSeries& b = rows[k].second < 0 ? falls : grows;
    b.at.push_back(double(k));
    b.value.push_back(100 * rows[k].second);
    m = std::max(m, 100 * std::fabs(rows[k].second));
  }
  double lo = -1.15 * m, hi = 1.15 * m;  // room for the value labels
  plot::NiceRange(&lo, &hi, 8);
  const std::string title = t.title + (t.rows.size() > n ? " (" + std::to_string(n) + " largest of " +
                                                               std::to_string(t.rows.size()) + " inputs)"
                                                         : std::string());
  plot::Chart c({.title = title, .x_label = t.axis, .width_px = 1100, .height_px = 34 + 26 * double(n) + 48 + plot::Chart::kNoteLine * double(t.notes.size()),
                 .x_min = lo, .x_max = hi, .x_ticks = 8, .y_categories = labels, .notes_below = t.notes});
  c.VLine(0, "#333", "none");
  if (t.noise_floor > 0) {
    const double f = 100 * t.noise_floor, top = double(n) - 0.5;
    c.Line({"noise floor ±" + F("%.2g", f) + " %", {f, f}, {-0.5, top}, "#555", 1.2, "4,3"});
    c.Line({"noise floor ±" + F("%.2g", f) + " %", {-f, -f}, {-0.5, top}, "#555", 1.2, "4,3"});
  }
  for (plot::BarSeries* b : {&grows, &falls}) {
    b->thickness = 0.7;
    if (!b->at.empty()) c.Bars(*b);
  }
  for (std::size_t k = 0; k < n; ++k) {
    // The value beyond the bar's end, or inside it (white) where the axis leaves no room.
    const double v = 100 * rows[k].second;
    const bool inside = std::fabs(v) > 0.75 * hi;
    const bool right = (v < 0) == inside;
    c.Annotate({.x = v, .y = double(k), .text = F("%+.1f", v) + " %", .anchor = right ? "start" : "end",
                .dx_px = right ? 4.0 : -4.0, .dy_px = 4, .colour = inside ? "#fff" : "#333"});
  }
  return c.Svg();
}

}  // namespace seedsim::montecarlo
