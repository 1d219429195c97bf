#include "plot/svg_chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace seedsim::plot {

namespace {

std::string Px(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

bool Finite(double v) { return std::isfinite(v); }

constexpr const char* kFont = "font-family=\"DejaVu Sans, Arial, sans-serif\"";

std::string Text(double x, double y, const std::string& text, int size = 11, const std::string& anchor = "middle",
                 const std::string& extra = "") {
  return "<text x=\"" + Px(x) + "\" y=\"" + Px(y) + "\" font-size=\"" + std::to_string(size) + "\" text-anchor=\"" +
         anchor + "\"" + (extra.empty() ? "" : " " + extra) + ">" + Escape(text) + "</text>\n";
}

// Approximate width of a text in px at a font size (for layout only).
double TextWidth(const std::string& s, int size) {
  std::size_t chars = 0;
  for (unsigned char c : s)
    if ((c & 0xC0) != 0x80) ++chars;  // count UTF-8 code points
  return double(chars) * size * 0.58;
}

std::string Header(double w, double h) {
  return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Px(w) + "\" height=\"" + Px(h) + "\" viewBox=\"0 0 " +
         Px(w) + " " + Px(h) + "\" " + kFont + ">\n<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
}

}  // namespace

// --- ticks -----------------------------------------------------------------------
double NiceStep(double range, int target) {
  if (!(range > 0) || !Finite(range)) return 1.0;
  target = std::max(1, target);
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double m = raw / mag;
  // The mantissa nearest (in ratio) to the raw step among 1, 2, 5, 10.
  double best = 1, err = 1e300;
  for (double c : {1.0, 2.0, 5.0, 10.0}) {
    const double e = std::fabs(std::log(m / c));
    if (e < err) err = e, best = c;
  }
  return best * mag;
}

namespace {
// k × step as the double nearest to the decimal value (3 × 0.1 -> 0.3, not
// 0.30000000000000004): divide by 1/step when that is a whole number.
double Multiple(double k, double step) {
  if (step < 1) {
    const double inv = std::round(1.0 / step);
    if (std::fabs(inv * step - 1.0) < 1e-12) return k / inv;
  }
  return k * step;
}
}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (lo > hi) std::swap(lo, hi);
  if (!(hi > lo)) return {lo};
  const double step = NiceStep(hi - lo, target);
  const double eps = 1e-9 * step;
  std::vector<double> t;
  for (double k = std::ceil((lo - eps) / step); k * step <= hi + eps; k += 1.0) {
    double v = Multiple(k, step);
    if (std::fabs(v) < eps) v = 0.0;
    t.push_back(v);
  }
  return t;
}

void NiceRange(double* lo, double* hi, int target) {
  if (*lo > *hi) std::swap(*lo, *hi);
  if (!(*hi > *lo)) {
    const double d = *lo == 0 ? 1.0 : std::fabs(*lo) * 0.1;
    *lo -= d;
    *hi += d;
  }
  const double step = NiceStep(*hi - *lo, target);
  *lo = Multiple(std::floor(*lo / step + 1e-9), step);
  *hi = Multiple(std::ceil(*hi / step - 1e-9), step);
}

std::vector<double> LogTicks(double lo, double hi) {
  std::vector<double> t;
  if (!(lo > 0) || !(hi > lo)) return t;
  const int k0 = int(std::floor(std::log10(lo) + 1e-9)), k1 = int(std::ceil(std::log10(hi) - 1e-9));
  std::vector<double> decades;
  for (int k = k0; k <= k1; ++k) {
    const double p = std::pow(10.0, k);
    if (p >= lo * (1 - 1e-9) && p <= hi * (1 + 1e-9)) decades.push_back(p);
  }
  if (decades.size() >= 3) return decades;
  for (int k = k0; k <= k1; ++k)
    for (double m : {1.0, 2.0, 5.0}) {
      const double v = m * std::pow(10.0, k);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) t.push_back(v);
    }
  return t;
}

std::string FormatTick(double v, double step) {
  char b[48];
  if (std::fabs(v) < 1e-12 * std::max(1.0, std::fabs(step))) v = 0.0;
  const double a = std::fabs(v);
  if ((a >= 1e6 || (a > 0 && a < 1e-4)) || step < 1e-6) {
    // Exponent form with the significant digits the step needs (ticks 10 µ
    // apart near 1.5e-3 must not all print as "0.0015").
    int sig = 3;
    if (a > 0 && step > 0) sig = std::clamp(int(std::floor(std::log10(a)) - std::floor(std::log10(step) + 1e-9)) + 1, 1, 15);
    std::snprintf(b, sizeof b, "%.*g", sig, v);
    return b;
  }
  int decimals = 0;
  if (step > 0) {
    // Enough decimals for the step (0.25 -> 2, 0.5 -> 1, 20 -> 0).
    for (decimals = 0; decimals < 8; ++decimals) {
      const double scaled = step * std::pow(10.0, decimals);
      if (std::fabs(scaled - std::round(scaled)) < 1e-6 * scaled) break;
    }
  }
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  std::string s = b;
  if (s == "-0" || s.rfind("-0.", 0) == 0) {
    bool zero = true;
    for (char c : s)
      if (c >= '1' && c <= '9') zero = false;
    if (zero) s = s.substr(1);
  }
  return s;
}

std::string Escape(const std::string& t) {
  std::string r;
  for (char c : t) {
    switch (c) {
      case '&': r += "&amp;"; break;
      case '<': r += "&lt;"; break;
      case '>': r += "&gt;"; break;
      case '"': r += "&quot;"; break;
      default: r += c;
    }
  }
  return r;
}

std::string Colour(int i) {
  static const char* k[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e",
                            "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};
  return k[((i % 10) + 10) % 10];
}

// --- Chart -----------------------------------------------------------------------
Chart::Chart(Options o) : o_(std::move(o)) {}

void Chart::Line(Series s) { items_.push_back({Item::kLine, std::move(s), {}, {}, 0}); }
void Chart::Points(Series s) { items_.push_back({Item::kPoints, std::move(s), {}, {}, 0}); }
void Chart::LinePoints(Series s) { items_.push_back({Item::kLinePoints, std::move(s), {}, {}, 0}); }
void Chart::Band(BandSeries b) { items_.push_back({Item::kBand, {}, std::move(b), {}, 0}); }
void Chart::Bars(BarSeries b) { items_.push_back({Item::kBars, {}, {}, std::move(b), 0}); }
void Chart::HLine(double y, const std::string& c, const std::string& d) {
  Series s;
  s.colour = c;
  s.dash = d;
  items_.push_back({Item::kHLine, s, {}, {}, y});
}
void Chart::VLine(double x, const std::string& c, const std::string& d) {
  Series s;
  s.colour = c;
  s.dash = d;
  items_.push_back({Item::kVLine, s, {}, {}, x});
}
void Chart::LegendNote(std::string text) { notes_.push_back(std::move(text)); }
void Chart::Annotate(TextLabel label) { labels_.push_back(std::move(label)); }

double Chart::LeftMargin() const {
  double w = 0;
  for (const std::string& c : o_.y_categories) w = std::max(w, TextWidth(c, 11));
  return o_.y_categories.empty() ? kLeft : std::max(kLeft, w + 16);
}
double Chart::BottomMargin() const { return kBottom + kNoteLine * double(o_.notes_below.size()); }

std::vector<std::pair<std::string, std::string>> Chart::LegendEntries() const {
  std::vector<std::pair<std::string, std::string>> e;
  auto add = [&](const std::string& l, const std::string& c) {
    if (l.empty()) return;
    for (const auto& x : e)
      if (x.first == l) return;
    e.emplace_back(l, c);
  };
  for (const Item& it : items_) {
    if (it.kind == Item::kBand) add(it.b.label, it.b.colour);
    else if (it.kind == Item::kBars) add(it.bar.label, it.bar.colour);
    else if (it.kind != Item::kHLine && it.kind != Item::kVLine) add(it.s.label, it.s.colour);
  }
  return e;
}

std::vector<std::string> Chart::LegendColours(const std::string& label) const {
  std::vector<std::string> c;
  auto add = [&](const std::string& l, const std::string& colour) {
    if (l == label && std::find(c.begin(), c.end(), colour) == c.end()) c.push_back(colour);
  };
  for (const Item& it : items_) {
    if (it.kind == Item::kBand) add(it.b.label, it.b.colour);
    else if (it.kind == Item::kBars) add(it.bar.label, it.bar.colour);
    else if (it.kind != Item::kHLine && it.kind != Item::kVLine) add(it.s.label, it.s.colour);
  }
  return c;
}

double Chart::NaturalLegendWidth() const {
  if (!o_.legend) return 0;
  double w = 0;
  for (const auto& [l, c] : LegendEntries()) w = std::max(w, TextWidth(l, 11) + 40);
  for (const std::string& n : notes_) w = std::max(w, TextWidth(n, 10) + 22);
  return w;
}

double Chart::LegendWidth() const {
  if (!o_.legend) return 0;
  if (o_.legend_width_px) return *o_.legend_width_px;
  return NaturalLegendWidth();
}

double Chart::Tx(double x) const { return o_.log_x ? std::log10(x) : x; }
double Chart::Ty(double y) const { return o_.log_y ? std::log10(y) : y; }

void Chart::ComputeRanges() const {
  double xl = std::numeric_limits<double>::infinity(), xh = -xl, yl = xl, yh = -xl;
  auto ax = [&](double x) {
    if (Finite(x) && (!o_.log_x || x > 0)) xl = std::min(xl, x), xh = std::max(xh, x);
  };
  auto ay = [&](double y) {
    if (Finite(y) && (!o_.log_y || y > 0)) yl = std::min(yl, y), yh = std::max(yh, y);
  };
  for (const Item& it : items_) {
    switch (it.kind) {
      case Item::kBand:
        for (double x : it.b.x) ax(x);
        for (double y : it.b.lo) ay(y);
        for (double y : it.b.hi) ay(y);
        break;
      case Item::kBars:
        for (std::size_t i = 0; i < it.bar.at.size(); ++i) {
          const double a0 = it.bar.at[i] - it.bar.thickness / 2, a1 = it.bar.at[i] + it.bar.thickness / 2;
          if (it.bar.horizontal) ay(a0), ay(a1), ax(it.bar.base), ax(it.bar.value[i]);
          else ax(a0), ax(a1), ay(it.bar.base), ay(it.bar.value[i]);
        }
        break;
      case Item::kHLine: ay(it.ref); break;
      case Item::kVLine: ax(it.ref); break;
      default:
        for (double x : it.s.x) ax(x);
        for (double y : it.s.y) ay(y);
    }
  }
  if (o_.zero_line) ay(0.0);
  if (!o_.y_categories.empty()) yl = -0.5, yh = double(o_.y_categories.size()) - 0.5;
  if (!(xh >= xl)) xl = o_.log_x ? 1 : 0, xh = o_.log_x ? 10 : 1;
  if (!(yh >= yl)) yl = o_.log_y ? 1 : 0, yh = o_.log_y ? 10 : 1;
  auto finish = [](bool log, double lo, double hi, const std::optional<double>& omin, const std::optional<double>& omax,
                   int target, double* r0, double* r1) {
    if (omin && omax) {  // both given: no widening (a category axis ends half a row out)
      *r0 = *omin, *r1 = *omax;
      if (!(*r1 > *r0)) *r1 = *r0 + (log ? *r0 * 9 : 1.0);
      return;
    }
    if (log) {
      lo = std::pow(10.0, std::floor(std::log10(lo) + 1e-9));
      hi = std::pow(10.0, std::ceil(std::log10(hi) - 1e-9));
      if (!(hi > lo)) hi = lo * 10;
    } else {
      NiceRange(&lo, &hi, target);
    }
    *r0 = omin ? *omin : lo;
    *r1 = omax ? *omax : hi;
    if (!(*r1 > *r0)) *r1 = *r0 + (log ? *r0 * 9 : 1.0);
  };
  finish(o_.log_x, xl, xh, o_.x_min, o_.x_max, o_.x_ticks, &x0_, &x1_);
  if (!o_.y_categories.empty())
    finish(false, yl, yh, o_.y_min ? o_.y_min : std::optional<double>(yl), o_.y_max ? o_.y_max : std::optional<double>(yh),
           o_.y_ticks, &y0_, &y1_);
  else
    finish(o_.log_y, yl, yh, o_.y_min, o_.y_max, o_.y_ticks, &y0_, &y1_);
}

void Chart::Ranges(double* x0, double* x1, double* y0, double* y1) const {
  ComputeRanges();
  *x0 = x0_, *x1 = x1_, *y0 = y0_, *y1 = y1_;
}

double Chart::PixelX(double x) const {
  const double a = Tx(x0_), b = Tx(x1_);
  return LeftMargin() + (Tx(x) - a) / (b - a) * (PlotRight() - LeftMargin());
}
double Chart::PixelY(double y) const {
  const double a = Ty(y0_), b = Ty(y1_);
  return o_.height_px - BottomMargin() - (Ty(y) - a) / (b - a) * (o_.height_px - BottomMargin() - kTop);
}

std::string Chart::Group(double dx, double dy) const {
  ComputeRanges();
  std::ostringstream s;
  const double L = LeftMargin(), R = PlotRight(), T = kTop, B = o_.height_px - BottomMargin();
  s << "<g transform=\"translate(" << Px(dx) << "," << Px(dy) << ")\">\n";
  s << Text((L + R) / 2, 20, o_.title, 13, "middle", "font-weight=\"bold\"");
  // Grid and ticks.
  const std::vector<double> xt = o_.log_x ? LogTicks(x0_, x1_) : NiceTicks(x0_, x1_, o_.x_ticks);
  const std::vector<double> yt = !o_.y_categories.empty() ? std::vector<double>()
                                 : o_.log_y                ? LogTicks(y0_, y1_)
                                                           : NiceTicks(y0_, y1_, o_.y_ticks);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : 1.0, ystep = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
  for (double v : xt) {
    const double px = PixelX(v);
    s << "<line x1=\"" << Px(px) << "\" y1=\"" << Px(T) << "\" x2=\"" << Px(px) << "\" y2=\"" << Px(B)
      << "\" stroke=\"#e5e5e5\"/>\n";
    s << "<line x1=\"" << Px(px) << "\" y1=\"" << Px(B) << "\" x2=\"" << Px(px) << "\" y2=\"" << Px(B + 4)
      << "\" stroke=\"#333\"/>\n";
    s << Text(px, B + 16, o_.log_x ? FormatTick(v, v) : FormatTick(v, xstep));
  }
  for (double v : yt) {
    const double py = PixelY(v);
    s << "<line x1=\"" << Px(L) << "\" y1=\"" << Px(py) << "\" x2=\"" << Px(R) << "\" y2=\"" << Px(py)
      << "\" stroke=\"#e5e5e5\"/>\n";
    s << "<line x1=\"" << Px(L - 4) << "\" y1=\"" << Px(py) << "\" x2=\"" << Px(L) << "\" y2=\"" << Px(py)
      << "\" stroke=\"#333\"/>\n";
    s << Text(L - 7, py + 4, o_.log_y ? FormatTick(v, v) : FormatTick(v, ystep), 11, "end");
  }
  for (std::size_t k = 0; k < o_.y_categories.size(); ++k) {
    const double py = PixelY(double(k));
    s << "<line x1=\"" << Px(L - 4) << "\" y1=\"" << Px(py) << "\" x2=\"" << Px(L) << "\" y2=\"" << Px(py)
      << "\" stroke=\"#333\"/>\n";
    s << Text(L - 7, py + 4, o_.y_categories[k], 11, "end");
  }
  s << Text((L + R) / 2, B + 38, o_.x_label, 12);
  for (std::size_t k = 0; k < o_.notes_below.size(); ++k)
    s << Text((L + R) / 2, B + 38 + kNoteLine * double(k + 1), o_.notes_below[k], 10, "middle", "fill=\"#555\"");
  const double ym = (T + B) / 2;
  s << Text(16, ym, o_.y_label, 12, "middle", "transform=\"rotate(-90 16 " + Px(ym) + ")\"");
  // Data, clipped to the plot area.
  // Unique within a document (panels of a Stack differ in offset), and the
  // same on every run, so regenerated files do not change.
  const std::string clip = "clip-" + std::to_string(std::lround(dx)) + "-" + std::to_string(std::lround(dy));
  s << "<clipPath id=\"" << clip << "\"><rect x=\"" << Px(L) << "\" y=\"" << Px(T) << "\" width=\"" << Px(R - L)
    << "\" height=\"" << Px(B - T) << "\"/></clipPath>\n<g clip-path=\"url(#" << clip << ")\">\n";
  if (o_.zero_line && y0_ < 0 && y1_ > 0)
    s << "<line x1=\"" << Px(L) << "\" y1=\"" << Px(PixelY(0)) << "\" x2=\"" << Px(R) << "\" y2=\"" << Px(PixelY(0))
      << "\" stroke=\"#555\" stroke-width=\"1\"/>\n";
  auto ok = [&](double x, double y) {
    return Finite(x) && Finite(y) && (!o_.log_x || x > 0) && (!o_.log_y || y > 0);
  };
  auto polyline = [&](const Series& se) {
    s << "<polyline fill=\"none\" stroke=\"" << se.colour << "\" stroke-width=\"" << Px(se.width) << "\"";
    if (!se.dash.empty()) s << " stroke-dasharray=\"" << se.dash << "\"";
    s << " points=\"";
    for (std::size_t i = 0; i < se.x.size() && i < se.y.size(); ++i)
      if (ok(se.x[i], se.y[i])) s << Px(PixelX(se.x[i])) << "," << Px(PixelY(se.y[i])) << " ";
    s << "\"/>\n";
  };
  auto markers = [&](const Series& se, double r) {
    for (std::size_t i = 0; i < se.x.size() && i < se.y.size(); ++i)
      if (ok(se.x[i], se.y[i]))
        s << "<circle cx=\"" << Px(PixelX(se.x[i])) << "\" cy=\"" << Px(PixelY(se.y[i])) << "\" r=\"" << Px(r)
          << "\" fill=\"" << se.colour << "\" fill-opacity=\"0.85\" stroke=\"#fff\" stroke-width=\"0.6\"/>\n";
  };
  // Bands first (underneath), then bars, lines, points.
  for (const Item& it : items_) {
    if (it.kind != Item::kBand) continue;
    const BandSeries& b = it.b;
    if (!(b.opacity > 0)) {  // outline only: both edges as solid lines
      for (const std::vector<double>* edge : {&b.hi, &b.lo}) {
        s << "<polyline fill=\"none\" stroke=\"" << b.colour << "\" stroke-width=\"1.1\" stroke-opacity=\"0.9\" points=\"";
        for (std::size_t i = 0; i < b.x.size() && i < edge->size(); ++i)
          if (ok(b.x[i], (*edge)[i])) s << Px(PixelX(b.x[i])) << "," << Px(PixelY((*edge)[i])) << " ";
        s << "\"/>\n";
      }
      continue;
    }
    s << "<polygon fill=\"" << b.colour << "\" fill-opacity=\"" << Px(b.opacity) << "\" stroke=\"" << b.colour
      << "\" stroke-opacity=\"0.5\" stroke-width=\"0.8\" points=\"";
    for (std::size_t i = 0; i < b.x.size(); ++i)
      if (ok(b.x[i], b.hi[i])) s << Px(PixelX(b.x[i])) << "," << Px(PixelY(b.hi[i])) << " ";
    for (std::size_t i = b.x.size(); i-- > 0;)
      if (ok(b.x[i], b.lo[i])) s << Px(PixelX(b.x[i])) << "," << Px(PixelY(b.lo[i])) << " ";
    s << "\"/>\n";
  }
  for (const Item& it : items_) {
    if (it.kind != Item::kBars) continue;
    const BarSeries& b = it.bar;
    for (std::size_t i = 0; i < b.at.size() && i < b.value.size(); ++i) {
      const double a0 = b.at[i] - b.thickness / 2, a1 = b.at[i] + b.thickness / 2;
      double px0, px1, py0, py1;
      if (b.horizontal) {
        px0 = PixelX(std::min(b.base, b.value[i])), px1 = PixelX(std::max(b.base, b.value[i]));
        py0 = PixelY(a1), py1 = PixelY(a0);
      } else {
        px0 = PixelX(a0), px1 = PixelX(a1);
        py0 = PixelY(std::max(b.base, b.value[i])), py1 = PixelY(std::min(b.base, b.value[i]));
      }
      s << "<rect x=\"" << Px(px0) << "\" y=\"" << Px(py0) << "\" width=\"" << Px(px1 - px0) << "\" height=\""
        << Px(py1 - py0) << "\" fill=\"" << b.colour << "\" fill-opacity=\"0.8\" stroke=\"#fff\" stroke-width=\"0.5\"/>\n";
    }
  }
  for (const Item& it : items_) {
    switch (it.kind) {
      case Item::kLine: polyline(it.s); break;
      case Item::kLinePoints: polyline(it.s); markers(it.s, 2.6); break;
      case Item::kHLine:
        s << "<line x1=\"" << Px(L) << "\" y1=\"" << Px(PixelY(it.ref)) << "\" x2=\"" << Px(R) << "\" y2=\""
          << Px(PixelY(it.ref)) << "\" stroke=\"" << it.s.colour << "\" stroke-dasharray=\"" << it.s.dash << "\"/>\n";
        break;
      case Item::kVLine:
        s << "<line x1=\"" << Px(PixelX(it.ref)) << "\" y1=\"" << Px(T) << "\" x2=\"" << Px(PixelX(it.ref))
          << "\" y2=\"" << Px(B) << "\" stroke=\"" << it.s.colour << "\" stroke-dasharray=\"" << it.s.dash << "\"/>\n";
        break;
      default: break;
    }
  }
  for (const Item& it : items_)
    if (it.kind == Item::kPoints) markers(it.s, std::max(2.8, it.s.width));  // width = marker radius, px (at least 2.8)
  s << "</g>\n";
  // Frame.
  s << "<rect x=\"" << Px(L) << "\" y=\"" << Px(T) << "\" width=\"" << Px(R - L) << "\" height=\"" << Px(B - T)
    << "\" fill=\"none\" stroke=\"#333\"/>\n";
  for (const TextLabel& t : labels_)
    if (Finite(t.x) && Finite(t.y))
      s << Text(PixelX(t.x) + t.dx_px, PixelY(t.y) + t.dy_px, t.text, t.size_px, t.anchor, "fill=\"" + t.colour + "\"");
  // Legend, right of the plot area.
  if (o_.legend) {
    double ly = T + 8;
    const double lx = R + 14;
    for (const auto& [label, colour] : LegendEntries()) {
      // One symbol per entry showing every series with this label: a band's
      // swatch (filled, or outlined for outline bands), bars, a line across it,
      // a dot on top.
      const BandSeries* band = nullptr;
      const BarSeries* bars = nullptr;
      const Series *line = nullptr, *pts = nullptr;
      for (const Item& it : items_) {
        if (it.kind == Item::kBand && it.b.label == label && !band) band = &it.b;
        else if (it.kind == Item::kBars && it.bar.label == label && !bars) bars = &it.bar;
        else if (it.kind == Item::kPoints && it.s.label == label && !pts) pts = &it.s;
        else if ((it.kind == Item::kLine || it.kind == Item::kLinePoints) && it.s.label == label && !line) line = &it.s;
        if (it.kind == Item::kLinePoints && it.s.label == label && !pts) pts = &it.s;
      }
      if (band) {
        const bool outline = !(band->opacity > 0);
        s << "<rect x=\"" << Px(lx) << "\" y=\"" << Px(ly - 7) << "\" width=\"18\" height=\"12\" fill=\"" << band->colour
          << "\" fill-opacity=\"" << (outline ? "0" : "0.25") << "\" stroke=\"" << band->colour << "\""
          << (outline ? " stroke-width=\"1.1\"" : "") << "/>\n";
      }
      if (bars)
        s << "<rect x=\"" << Px(lx) << "\" y=\"" << Px(ly - 6) << "\" width=\"18\" height=\"10\" fill=\"" << bars->colour
          << "\" fill-opacity=\"0.8\" stroke=\"" << bars->colour << "\"/>\n";
      if (line)
        s << "<line x1=\"" << Px(lx) << "\" y1=\"" << Px(ly - 1) << "\" x2=\"" << Px(lx + 18) << "\" y2=\"" << Px(ly - 1)
          << "\" stroke=\"" << line->colour << "\" stroke-width=\"2\""
          << (line->dash.empty() ? "" : " stroke-dasharray=\"" + line->dash + "\"") << "/>\n";
      if (pts)
        s << "<circle cx=\"" << Px(lx + 9) << "\" cy=\"" << Px(ly - 1) << "\" r=\"3\" fill=\"" << pts->colour
          << "\" stroke=\"#fff\" stroke-width=\"0.6\"/>\n";
      s << Text(lx + 24, ly + 3, label, 11, "start");
      ly += 17;
    }
    for (const std::string& n : notes_) {
      s << Text(lx, ly + 3, n, 10, "start", "fill=\"#444\"");
      ly += 15;
    }
  }
  s << "</g>\n";
  return s.str();
}

std::string Chart::Svg() const { return Header(o_.width_px, o_.height_px) + Group(0, 0) + "</svg>\n"; }

std::string Stack(const std::vector<const Chart*>& panels) {
  double w = 0, h = 0;
  for (const Chart* c : panels) w = std::max(w, c->width_px()), h += c->height_px();
  std::string s = Header(w, h);
  double y = 0;
  for (const Chart* c : panels) {
    s += c->Group(0, y);
    y += c->height_px();
  }
  return s + "</svg>\n";
}

std::string Grid(const std::vector<const Chart*>& panels, int columns, const std::string& title) {
  columns = std::max(1, columns);
  double cw = 0, chh = 0;
  for (const Chart* c : panels) cw = std::max(cw, c->width_px()), chh = std::max(chh, c->height_px());
  const std::size_t rows = (panels.size() + std::size_t(columns) - 1) / std::size_t(columns);
  const double top = title.empty() ? 0.0 : 30.0;
  const double w = cw * double(std::min<std::size_t>(panels.size(), std::size_t(columns))), h = top + chh * double(rows);
  std::string s = Header(w, h);
  if (!title.empty()) s += Text(w / 2, 21, title, 15, "middle", "font-weight=\"bold\"");
  for (std::size_t k = 0; k < panels.size(); ++k)
    s += panels[k]->Group(cw * double(k % std::size_t(columns)), top + chh * double(k / std::size_t(columns)));
  return s + "</svg>\n";
}

// --- Heatmap ---------------------------------------------------------------------
Heatmap::Heatmap(Options o, std::vector<double> xs, std::vector<double> ys)
    : o_(std::move(o)), xs_(std::move(xs)), ys_(std::move(ys)), v_(xs_.size() * ys_.size(), NAN) {}

void Heatmap::Set(std::size_t i, std::size_t j, double v) { v_.at(i * ys_.size() + j) = v; }
void Heatmap::Marks(MarkSeries m) { marks_.push_back(std::move(m)); }

double Heatmap::Top() const {
  for (const MarkSeries& m : marks_)
    if (!m.label.empty()) return kTop + kLegendRow;
  return kTop;
}

double Heatmap::PixelX(double x) const {
  if (xs_.size() < 2 || xs_.back() == xs_.front()) return CellCentreX(0);
  return CellCentreX(0) + (x - xs_.front()) / (xs_.back() - xs_.front()) * (CellCentreX(xs_.size() - 1) - CellCentreX(0));
}
double Heatmap::PixelY(double y) const {
  if (ys_.size() < 2 || ys_.back() == ys_.front()) return CellCentreY(0);
  return CellCentreY(0) + (y - ys_.front()) / (ys_.back() - ys_.front()) * (CellCentreY(ys_.size() - 1) - CellCentreY(0));
}

double Heatmap::CellCentreX(std::size_t i) const {
  const double w = (PlotRight() - kLeft) / double(std::max<std::size_t>(1, xs_.size()));
  return kLeft + (double(i) + 0.5) * w;
}
double Heatmap::CellCentreY(std::size_t j) const {
  const double B = o_.height_px - kBottom;
  const double h = (B - Top()) / double(std::max<std::size_t>(1, ys_.size()));
  return B - (double(j) + 0.5) * h;  // row 0 at the bottom
}

void Heatmap::ColourRange(double* lo, double* hi) const {
  double l = std::numeric_limits<double>::infinity(), h = -l;
  for (double v : v_)
    if (Finite(v)) l = std::min(l, v), h = std::max(h, v);
  if (!(h >= l)) l = 0, h = 1;
  if (o_.log_colour) {
    // Decades around the data: up to three below the top one.
    h = h > 0 ? std::pow(10.0, std::ceil(std::log10(h) - 1e-9)) : 1.0;
    l = std::max(l, h * 1e-3);
    l = l > 0 ? std::pow(10.0, std::floor(std::log10(l) + 1e-9)) : h * 1e-3;
  } else {
    if (l >= 0) l = 0;
    NiceRange(&l, &h, 5);
  }
  *lo = o_.v_min ? *o_.v_min : l;
  *hi = o_.v_max ? *o_.v_max : h;
  if (o_.log_colour && !(*lo > 0)) *lo = *hi * 1e-3;
  if (!(*hi > *lo)) *hi = o_.log_colour ? *lo * 10 : *lo + 1;
}

double Heatmap::Scale(double v, double lo, double hi) const {
  if (o_.log_colour) {
    if (!(v > lo)) return 0.0;
    return std::clamp((std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo)), 0.0, 1.0);
  }
  return std::clamp((v - lo) / (hi - lo), 0.0, 1.0);
}

std::string Heatmap::ColourOf(double v) const {
  if (!Finite(v)) return "#dddddd";
  double lo, hi;
  ColourRange(&lo, &hi);
  const double t = Scale(v, lo, hi);
  // Sequential yellow -> orange -> red scale.
  static const int stops[5][3] = {{255, 255, 204}, {254, 204, 92}, {253, 141, 60}, {240, 59, 32}, {189, 0, 38}};
  const double p = t * 4;
  const int k = std::min(3, int(p));
  const double f = p - k;
  char b[16];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", int(std::lround(stops[k][0] + f * (stops[k + 1][0] - stops[k][0]))),
                int(std::lround(stops[k][1] + f * (stops[k + 1][1] - stops[k][1]))),
                int(std::lround(stops[k][2] + f * (stops[k + 1][2] - stops[k][2]))));
  return b;
}

std::string Heatmap::Svg() const {
  std::ostringstream s;
  s << Header(o_.width_px, o_.height_px);
  const double L = kLeft, R = PlotRight(), T = Top(), B = o_.height_px - kBottom;
  const double cw = (R - L) / double(std::max<std::size_t>(1, xs_.size()));
  const double ch = (B - T) / double(std::max<std::size_t>(1, ys_.size()));
  s << Text((L + R) / 2, 20, o_.title, 13, "middle", "font-weight=\"bold\"");
  double lo, hi;
  ColourRange(&lo, &hi);
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin;  // the data's extent, for the bar's end labels
  for (std::size_t i = 0; i < xs_.size(); ++i)
    for (std::size_t j = 0; j < ys_.size(); ++j) {
      const double v = v_[i * ys_.size() + j];
      if (Finite(v)) dmin = std::min(dmin, v), dmax = std::max(dmax, v);
      const double x = L + double(i) * cw, y = B - double(j + 1) * ch;
      const std::string fill = ColourOf(v);
      s << "<rect x=\"" << Px(x) << "\" y=\"" << Px(y) << "\" width=\"" << Px(cw) << "\" height=\"" << Px(ch)
        << "\" fill=\"" << fill << "\"";
      if (o_.cell_gap_px > 0)
        s << " stroke=\"#fff\" stroke-width=\"" << Px(o_.cell_gap_px) << "\"";
      else
        s << " stroke=\"" << fill << "\" stroke-width=\"0.6\"";  // covers antialiasing seams between cells
      s << "/>\n";
      if (!o_.cell_format.empty() && Finite(v)) {
        char txt[48];
        std::snprintf(txt, sizeof txt, o_.cell_format.c_str(), v);
        const bool dark = Scale(v, lo, hi) > 0.62;
        s << Text(CellCentreX(i), CellCentreY(j) + 4, txt, 12, "middle", dark ? "fill=\"#fff\"" : "fill=\"#111\"");
      }
    }
  // Marks at their data positions.
  for (const MarkSeries& m : marks_)
    for (std::size_t k = 0; k < m.x.size() && k < m.y.size(); ++k) {
      const double px = PixelX(m.x[k]), py = PixelY(m.y[k]);
      if (m.shape == "diamond")
        s << "<polygon points=\"" << Px(px) << "," << Px(py - 6) << " " << Px(px + 5) << "," << Px(py) << " " << Px(px)
          << "," << Px(py + 6) << " " << Px(px - 5) << "," << Px(py) << "\" fill=\"" << m.colour
          << "\" stroke=\"#fff\" stroke-width=\"1\"/>\n";
      else if (m.shape == "square")
        s << "<rect x=\"" << Px(px - 4) << "\" y=\"" << Px(py - 4) << "\" width=\"8\" height=\"8\" fill=\"" << m.colour
          << "\" stroke=\"#fff\" stroke-width=\"1\"/>\n";
      else
        s << "<circle cx=\"" << Px(px) << "\" cy=\"" << Px(py) << "\" r=\"3.6\" fill=\"none\" stroke=\"#fff\" stroke-width=\"3\"/>\n"
          << "<circle cx=\"" << Px(px) << "\" cy=\"" << Px(py) << "\" r=\"3.6\" fill=\"none\" stroke=\"" << m.colour
          << "\" stroke-width=\"1.4\"/>\n";
    }
  // Axis ticks: one per cell at its centre with the cell's value, or nice
  // ticks on a linear axis through the cell centres.
  auto label = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return std::string(b);
  };
  auto xtick = [&](double px, const std::string& text) {
    s << "<line x1=\"" << Px(px) << "\" y1=\"" << Px(B) << "\" x2=\"" << Px(px) << "\" y2=\"" << Px(B + 4)
      << "\" stroke=\"#333\"/>\n"
      << Text(px, B + 16, text);
  };
  auto ytick = [&](double py, const std::string& text) {
    s << "<line x1=\"" << Px(L - 4) << "\" y1=\"" << Px(py) << "\" x2=\"" << Px(L) << "\" y2=\"" << Px(py)
      << "\" stroke=\"#333\"/>\n"
      << Text(L - 7, py + 4, text, 11, "end");
  };
  if (o_.numeric_axes && xs_.size() > 1 && ys_.size() > 1) {
    const auto xt = NiceTicks(std::min(xs_.front(), xs_.back()), std::max(xs_.front(), xs_.back()), 6);
    const auto yt = NiceTicks(std::min(ys_.front(), ys_.back()), std::max(ys_.front(), ys_.back()), 5);
    const double xst = xt.size() > 1 ? xt[1] - xt[0] : 1.0, yst = yt.size() > 1 ? yt[1] - yt[0] : 1.0;
    for (double v : xt) xtick(PixelX(v), FormatTick(v, xst));
    for (double v : yt) ytick(PixelY(v), FormatTick(v, yst));
  } else {
    for (std::size_t i = 0; i < xs_.size(); ++i) xtick(CellCentreX(i), label(xs_[i]));
    for (std::size_t j = 0; j < ys_.size(); ++j) ytick(CellCentreY(j), label(ys_[j]));
  }
  s << "<rect x=\"" << Px(L) << "\" y=\"" << Px(T) << "\" width=\"" << Px(R - L) << "\" height=\"" << Px(B - T)
    << "\" fill=\"none\" stroke=\"#333\"/>\n";
  s << Text((L + R) / 2, o_.height_px - 10, o_.x_label, 12);
  const double ym = (T + B) / 2;
  s << Text(16, ym, o_.y_label, 12, "middle", "transform=\"rotate(-90 16 " + Px(ym) + ")\"");
  // Legend of the marks, one row under the title.
  {
    double lx = L;
    const double ly = kTop + 4;
    for (const MarkSeries& m : marks_) {
      if (m.label.empty()) continue;
      if (m.shape == "diamond")
        s << "<polygon points=\"" << Px(lx + 6) << "," << Px(ly - 6) << " " << Px(lx + 11) << "," << Px(ly) << " "
          << Px(lx + 6) << "," << Px(ly + 6) << " " << Px(lx + 1) << "," << Px(ly) << "\" fill=\"" << m.colour << "\"/>\n";
      else if (m.shape == "square")
        s << "<rect x=\"" << Px(lx + 2) << "\" y=\"" << Px(ly - 4) << "\" width=\"8\" height=\"8\" fill=\"" << m.colour << "\"/>\n";
      else
        s << "<circle cx=\"" << Px(lx + 6) << "\" cy=\"" << Px(ly) << "\" r=\"3.6\" fill=\"none\" stroke=\"" << m.colour
          << "\" stroke-width=\"1.4\"/>\n";
      s << Text(lx + 16, ly + 4, m.label, 11, "start");
      lx += 16 + TextWidth(m.label, 11) + 18;
    }
  }
  // Colour bar: 40 slices, nice ticks (decades on a log scale), label.
  const double bx = R + kBarGap;
  const int slices = 40;
  auto at = [&](double t) {  // value at fraction t of the bar
    return o_.log_colour ? lo * std::pow(hi / lo, t) : lo + (hi - lo) * t;
  };
  for (int k = 0; k < slices; ++k) {
    const double y0 = B - (B - T) * double(k + 1) / slices;
    s << "<rect x=\"" << Px(bx) << "\" y=\"" << Px(y0) << "\" width=\"" << Px(kBarWidth) << "\" height=\""
      << Px((B - T) / slices + 0.5) << "\" fill=\"" << ColourOf(at((k + 0.5) / slices)) << "\"/>\n";
  }
  s << "<rect x=\"" << Px(bx) << "\" y=\"" << Px(T) << "\" width=\"" << Px(kBarWidth) << "\" height=\"" << Px(B - T)
    << "\" fill=\"none\" stroke=\"#333\"/>\n";
  std::vector<double> bt = o_.log_colour ? LogTicks(lo, hi) : NiceTicks(lo, hi, 5);
  if (o_.log_colour) {  // the ends labelled too: they say what the capped colours stand for
    if (bt.empty() || bt.front() > lo * (1 + 1e-9)) bt.insert(bt.begin(), lo);
    if (bt.back() < hi * (1 - 1e-9)) bt.push_back(hi);
  }
  const double bstep = bt.size() > 1 ? bt[1] - bt[0] : 1.0;
  const double rel = 1e-9 * std::max(std::fabs(lo), std::fabs(hi));
  for (double v : bt) {
    const double py = B - Scale(v, lo, hi) * (B - T);
    std::string text = o_.log_colour ? FormatTick(v, v) : FormatTick(v, bstep);
    // Ends of a capped scale: the colour there stands for everything beyond.
    if (std::fabs(v - hi) <= rel && dmax > hi * (1 + 1e-9) + rel) text = "≥ " + text;
    if (std::fabs(v - lo) <= rel && dmin < lo - rel && (o_.log_colour || lo != 0)) text = "≤ " + text;
    s << "<line x1=\"" << Px(bx + kBarWidth) << "\" y1=\"" << Px(py) << "\" x2=\"" << Px(bx + kBarWidth + 4)
      << "\" y2=\"" << Px(py) << "\" stroke=\"#333\"/>\n"
      << Text(bx + kBarWidth + 7, py + 4, text, 11, "start");
  }
  const double lxp = bx + kBarWidth + 50;
  s << Text(lxp, ym, o_.colour_label, 12, "middle", "transform=\"rotate(-90 " + Px(lxp) + " " + Px(ym) + ")\"");
  s << "</svg>\n";
  return s.str();
}

}  // namespace seedsim::plot
