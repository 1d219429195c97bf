// seedsim::plot — the one SVG chart writer of seedsim: line, scatter, band and
// bar charts (linear or log axes), stacked panels sharing an x axis, and heat
// maps with a colour bar. Used by the calibration report; meant for any other
// report (Pareto fronts, histograms, tornado charts).
//
// Axes get "nice" ticks: steps of 1, 2 or 5 × 10^n (NiceTicks), decades on log
// axes (LogTicks), labels formatted to the step's precision (FormatTick).
// Category axes (Options::y_categories) put text labels on the y axis instead
// of numbers (tornado charts: one row per input). Text annotations
// (Chart::Annotate) sit at data coordinates, unclipped. Notes under the x label
// (Options::notes_below) explain a chart in full sentences.
// Series with a label appear in a legend to the right of the plot area, so
// labels never sit on the data; series sharing a label share one legend entry
// whose symbol shows each of them (a band's swatch with its line across it).
// Legend notes are text lines without a symbol (what the dots mean). All
// coordinates are data units; the output is a standalone SVG document (UTF-8),
// text escaped.
//
// Example:
//   plot::Chart c({.title = "reading vs kappa", .x_label = "kappa (g/cm²)", .y_label = "reading (V)"});
//   c.Band({x, lo, hi, "#1f77b4", "A = 4 mm"});   // one legend entry: swatch and line
//   c.Line({"A = 4 mm", x, y, "#1f77b4"});
//   c.LegendNote("shaded: 95 % prediction band");
//   c.Points({"", xs, ys, "#1f77b4"});
//   WriteFile("curve.svg", c.Svg());
//
// Thread-safety: objects are independent; no shared state.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace seedsim::plot {

// --- ticks ---------------------------------------------------------------------
// A step of 1, 2 or 5 × 10^n giving about `target` intervals over `range` (> 0).
double NiceStep(double range, int target = 5);
// Multiples of NiceStep(hi - lo, target) inside [lo, hi] (ends included, to
// within 1e-9 of the step). lo == hi gives {lo}.
std::vector<double> NiceTicks(double lo, double hi, int target = 5);
// [lo, hi] widened outwards to multiples of the nice step.
void NiceRange(double* lo, double* hi, int target = 5);
// Log axis (0 < lo < hi): powers of ten inside [lo, hi]; with fewer than three
// of them, also 2× and 5× each power.
std::vector<double> LogTicks(double lo, double hi);
// A tick label with as many decimals as `step` needs ("0.5", "1.25", "20");
// exponent form for very large or small numbers. -0 prints as 0.
std::string FormatTick(double value, double step);
// Escapes &, <, > and " for SVG text.
std::string Escape(const std::string& text);

// A qualitative colour (Tableau-10 style), cycling over index.
std::string Colour(int index);

// --- series --------------------------------------------------------------------
struct Series {
  std::string label;           // legend text; empty: not in the legend
  std::vector<double> x, y;
  std::string colour = "#1f77b4";
  double width = 1.6;          // line width, px; for Points the marker radius (at least 2.8)
  std::string dash;            // SVG stroke-dasharray, e.g. "4,3"
};
struct BandSeries {            // a filled region between lo(x) and hi(x)
  std::vector<double> x, lo, hi;
  std::string colour = "#1f77b4";
  std::string label;
  double opacity = 0.18;       // fill opacity; 0: outline only (the edges drawn solid, for overlapping bands)
};
struct BarSeries {             // vertical bars centred on x (or horizontal: centred on y)
  std::string label;
  std::vector<double> at, value;  // bar centre and height (length for horizontal bars)
  double thickness = 0.8;         // in data units along `at`
  double base = 0.0;              // bars run from base to value
  std::string colour = "#1f77b4";
  bool horizontal = false;        // tornado charts: bars along x, centred on y
};

class Chart {
 public:
  struct Options {
    std::string title, x_label, y_label;
    double width_px = 600, height_px = 380;
    bool log_x = false, log_y = false;
    // Axis limits; unset: from the data, widened to nice ticks.
    std::optional<double> x_min, x_max, y_min, y_max;
    bool zero_line = false;    // a horizontal line at y = 0 (residual plots)
    int x_ticks = 6, y_ticks = 5;  // about this many intervals
    bool legend = true;
    // Legend column width (px); unset: from the longest label. Set it alike on
    // panels of a Stack or Grid so their plot areas line up.
    std::optional<double> legend_width_px;
    // Category axis: label k at y = k (k = 0 at the bottom), no numeric y ticks;
    // the y range defaults to [-0.5, n - 0.5] and the left margin widens to the
    // longest label.
    std::vector<std::string> y_categories;
    // Lines of small grey text under the x label (the bottom margin grows).
    std::vector<std::string> notes_below;
  };
  // A text annotation at data coordinates (x, y), shifted by (dx_px, dy_px);
  // drawn above the data and not clipped to the plot area.
  struct TextLabel {
    double x = 0, y = 0;
    std::string text;
    std::string anchor = "start";  // SVG text-anchor: start, middle, end
    double dx_px = 0, dy_px = 0;
    std::string colour = "#333";
    int size_px = 10;
  };
  explicit Chart(Options options);

  void Line(Series s);
  void Points(Series s);
  void LinePoints(Series s);   // line with markers
  void Band(BandSeries b);
  void Bars(BarSeries b);
  // Horizontal / vertical reference lines (not in the legend).
  void HLine(double y, const std::string& colour = "#888", const std::string& dash = "4,3");
  void VLine(double x, const std::string& colour = "#888", const std::string& dash = "4,3");
  // A text line in the legend, after the entries, without a symbol.
  void LegendNote(std::string text);
  void Annotate(TextLabel label);

  // The axis ranges after the data and the options are applied.
  void Ranges(double* x0, double* x1, double* y0, double* y1) const;
  // The chart as a standalone SVG document, or as a group at (dx, dy) for Stack.
  std::string Svg() const;
  std::string Group(double dx, double dy) const;
  double width_px() const { return o_.width_px; }
  double height_px() const { return o_.height_px; }
  // Pixel positions of a data point (after Ranges), for tests and annotations.
  double PixelX(double x) const;
  double PixelY(double y) const;
  // Legend entries in order (label, colour of the first series with that label).
  std::vector<std::pair<std::string, std::string>> LegendEntries() const;
  // Every colour drawn with that legend label (a band and its line may differ).
  std::vector<std::string> LegendColours(const std::string& label) const;
  // The width the legend column takes (px, 0 without entries).
  double LegendWidth() const;
  // The width the legend needs for its own text (ignores legend_width_px).
  double NaturalLegendWidth() const;
  // Sets Options::legend_width_px (panels of a Stack or Grid made alike).
  void SetLegendWidth(double px) { o_.legend_width_px = px; }

  static constexpr double kLeft = 72, kTop = 34, kBottom = 48, kRightNoLegend = 24;
  static constexpr double kNoteLine = 14;  // px per line of Options::notes_below
  // The margins in use (kLeft / kBottom, or wider for categories and notes).
  double LeftMargin() const;
  double BottomMargin() const;

 private:
  struct Item {
    enum Kind { kLine, kPoints, kLinePoints, kBand, kBars, kHLine, kVLine } kind;
    Series s;
    BandSeries b;
    BarSeries bar;
    double ref = 0;
  };
  double PlotRight() const { return o_.width_px - LegendWidth() - kRightNoLegend; }
  double Tx(double x) const;  // to axis coordinate (log10 on log axes)
  double Ty(double y) const;
  Options o_;
  std::vector<Item> items_;
  std::vector<std::string> notes_;
  std::vector<TextLabel> labels_;
  // Cached ranges (recomputed on each Svg()).
  mutable double x0_ = 0, x1_ = 1, y0_ = 0, y1_ = 1;
  void ComputeRanges() const;
};

// Panels stacked top to bottom in one SVG (e.g. a curve and its residuals).
std::string Stack(const std::vector<const Chart*>& panels);
// Small multiples: panels in rows of `columns`, left to right, top to bottom,
// each cell as large as the largest panel; an optional title across the top.
std::string Grid(const std::vector<const Chart*>& panels, int columns, const std::string& title = "");

// A heat map over a grid of cells, e.g. the error per (f, A) setting: cell
// (i, j) is column i (x value x_values[i]) and row j (y value y_values[j]);
// ticks sit at cell centres; a colour bar with nice ticks at the right.
// For a field sampled on a fine, evenly spaced mesh, `numeric_axes` puts nice
// ticks on the axes instead (cells then sit at their values on a linear axis),
// and Marks() marks points (grid nodes, chosen settings) at their values, with
// a legend under the title.
class Heatmap {
 public:
  struct Options {
    std::string title, x_label, y_label, colour_label;
    double width_px = 560, height_px = 380;
    std::optional<double> v_min, v_max;  // colour scale; unset: from the data (v_min 0 if all >= 0)
    std::string cell_format = "%.2f";    // printf format of the cell text; empty: no text
    bool numeric_axes = false;           // nice ticks on linear axes (values must be evenly spaced), not one per cell
    double cell_gap_px = 1.5;            // white line between cells; 0 for a continuous field
    // Log colour scale (needs v_min > 0 and v_max): values at or below v_min get
    // the lowest colour, at or above v_max the highest; the bar's end labels say
    // "≤" / "≥" when data lie beyond them. Without it, values beyond v_max are
    // capped the same way (a capped linear scale).
    bool log_colour = false;
  };
  struct MarkSeries {
    std::string label;           // legend text; empty: not in the legend
    std::vector<double> x, y;    // data values (between the first and last x_values / y_values)
    std::string shape = "circle";  // "circle" (open ring), "diamond" or "square" (filled)
    std::string colour = "#000";
  };
  Heatmap(Options options, std::vector<double> x_values, std::vector<double> y_values);
  // NaN leaves a cell empty (grey).
  void Set(std::size_t i, std::size_t j, double value);
  void Marks(MarkSeries m);
  // Pixel position of a data value along the axes (linear between the first
  // and last cell centres; evenly spaced values).
  double PixelX(double x) const;
  double PixelY(double y) const;
  std::string Svg() const;
  // Geometry (pixels) for tests: centre of cell (i, j), and the colour of a value.
  double CellCentreX(std::size_t i) const;
  double CellCentreY(std::size_t j) const;
  std::string ColourOf(double value) const;
  void ColourRange(double* lo, double* hi) const;

  static constexpr double kLeft = 72, kTop = 34, kBottom = 48, kBarWidth = 16, kBarGap = 18, kBarLabels = 70;
  static constexpr double kLegendRow = 20;  // extra top margin when marks have a legend

 private:
  double PlotRight() const { return o_.width_px - kBarWidth - kBarGap - kBarLabels; }
  double Top() const;
  double Scale(double v, double lo, double hi) const;  // 0..1 along the colour scale
  Options o_;
  std::vector<double> xs_, ys_;
  std::vector<double> v_;  // column-major: i * ys_.size() + j
  std::vector<MarkSeries> marks_;
};

}  // namespace seedsim::plot
