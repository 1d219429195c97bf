#include "plot/svg_chart.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <regex>
#include <string>

using namespace seedsim::plot;

namespace {
// Mantissa of a step: 1, 2 or 5 for a nice step.
double Mantissa(double step) { return step / std::pow(10.0, std::floor(std::log10(step) + 1e-12)); }
int Count(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}
}  // namespace

TEST(Ticks, StepsAreOneTwoOrFiveTimesAPowerOfTen) {
  EXPECT_DOUBLE_EQ(NiceStep(1.0, 5), 0.2);
  EXPECT_DOUBLE_EQ(NiceStep(10.0, 5), 2.0);
  EXPECT_DOUBLE_EQ(NiceStep(3.0269, 5), 0.5);
  EXPECT_DOUBLE_EQ(NiceStep(0.047, 5), 0.01);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> e(-6, 6), u(0, 1);
  for (int k = 0; k < 2000; ++k) {
    const double range = std::pow(10.0, e(rng)) * (1 + 9 * u(rng));
    const double step = NiceStep(range, 5);
    const double m = Mantissa(step);
    EXPECT_TRUE(std::fabs(m - 1) < 1e-9 || std::fabs(m - 2) < 1e-9 || std::fabs(m - 5) < 1e-9) << range << " " << step;
    const double intervals = range / step;
    EXPECT_GE(intervals, 2.0) << range;
    EXPECT_LE(intervals, 12.5) << range;
  }
}

TEST(Ticks, TicksAreMultiplesOfTheStepInsideTheRange) {
  // The old report's axis: 0 .. 3.0269 gave ticks at quarters (0.7567, ...).
  EXPECT_EQ(NiceTicks(0, 3.0269), (std::vector<double>{0, 0.5, 1, 1.5, 2, 2.5, 3}));
  EXPECT_EQ(NiceTicks(-0.3, 0.3, 6), (std::vector<double>{-0.3, -0.2, -0.1, 0, 0.1, 0.2, 0.3}));
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-100, 100), w(1e-3, 50);
  for (int k = 0; k < 2000; ++k) {
    const double lo = u(rng), hi = lo + w(rng);
    const auto t = NiceTicks(lo, hi, 5);
    ASSERT_GE(t.size(), 2u) << lo << " " << hi;
    const double step = NiceStep(hi - lo, 5);
    for (double v : t) {
      EXPECT_GE(v, lo - 1e-9 * step);
      EXPECT_LE(v, hi + 1e-9 * step);
      EXPECT_NEAR(v / step, std::round(v / step), 1e-6) << v << " step " << step;
    }
  }
}

TEST(Ticks, NiceRangeWidensToTicks) {
  double lo = 0.4725, hi = 3.0269;
  NiceRange(&lo, &hi);
  EXPECT_DOUBLE_EQ(lo, 0.0);
  EXPECT_DOUBLE_EQ(hi, 3.5);
  lo = 2.98, hi = 3.41;  // 0.43 / 5 intervals -> step 0.1
  NiceRange(&lo, &hi);
  EXPECT_EQ(lo, 2.9);
  EXPECT_EQ(hi, 3.5);
}

TEST(Ticks, LogAxes) {
  EXPECT_EQ(LogTicks(1, 1000), (std::vector<double>{1, 10, 100, 1000}));
  EXPECT_EQ(LogTicks(1e-3, 1e2).size(), 6u);
  // Less than three decades: 1, 2, 5 of each.
  const auto t = LogTicks(1, 50);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_DOUBLE_EQ(t[1], 2);
  EXPECT_DOUBLE_EQ(t[2], 5);
  EXPECT_DOUBLE_EQ(t[5], 50);
}

TEST(Ticks, LabelsHaveTheStepsPrecision) {
  EXPECT_EQ(FormatTick(0.30000000000000004, 0.1), "0.3");
  EXPECT_EQ(FormatTick(1.5, 0.5), "1.5");
  EXPECT_EQ(FormatTick(2, 0.5), "2.0");
  EXPECT_EQ(FormatTick(0.75, 0.25), "0.75");
  EXPECT_EQ(FormatTick(20, 5), "20");
  EXPECT_EQ(FormatTick(-1e-17, 0.1), "0.0");
  EXPECT_EQ(FormatTick(2e-5, 1e-5), "2e-05");
  EXPECT_EQ(Escape("A < 5 & \"x\""), "A &lt; 5 &amp; &quot;x&quot;");
}

TEST(Chart, LegendListsLabelledSeriesOnceToTheRightOfThePlot) {
  Chart c({.title = "t", .x_label = "kappa (g/cm²)", .y_label = "reading (V)"});
  std::vector<double> x = {0.2, 1.0, 1.8};
  for (int a = 0; a < 3; ++a) {
    c.Band({x, {1.0, 2.0, 3.0}, {1.2, 2.2, 3.2}, Colour(a), ""});
    c.Line({"A = " + std::to_string(3 + a) + " mm", x, {1.1, 2.1, 3.1}, Colour(a)});
    c.Points({"", x, {1.1, 2.15, 3.05}, Colour(a)});
  }
  c.Band({x, {0, 0, 0}, {0, 0, 0}, "#999", "95 % prediction band"});
  const auto e = c.LegendEntries();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].first, "A = 3 mm");
  EXPECT_EQ(e[3].first, "95 % prediction band");
  const std::string svg = c.Svg();
  // Legend text starts right of the last data pixel.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, std::regex(R"re(<text x="([0-9.]+)"[^>]*text-anchor="start">A = 3 mm)re")));
  EXPECT_GT(std::stod(m[1]), c.PixelX(1.8));
  // Bands are filled polygons, drawn under the lines.
  EXPECT_EQ(Count(svg, "<polygon"), 4);
  EXPECT_LT(svg.find("<polygon"), svg.find("<polyline"));
  EXPECT_EQ(Count(svg, "<text"), Count(svg, "</text>"));
  EXPECT_EQ(svg.find("<text x=\"0"), std::string::npos);
}

TEST(Chart, AutomaticRangesAreNiceAndContainTheData) {
  Chart c({.title = "r"});
  c.Points({"", {0.2, 1.8}, {2.98, 3.41}, "#000"});
  double x0, x1, y0, y1;
  c.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_LE(x0, 0.2);
  EXPECT_GE(x1, 1.8);
  EXPECT_EQ(y0, 2.9);
  EXPECT_EQ(y1, 3.5);
  // Pixels: the range maps onto the plot area.
  EXPECT_DOUBLE_EQ(c.PixelX(x0), Chart::kLeft);
  EXPECT_DOUBLE_EQ(c.PixelY(y0), c.height_px() - Chart::kBottom);
}

TEST(Chart, LogAxesPlaceDecadesEvenly) {
  Chart c({.title = "pareto", .log_x = true, .log_y = true});
  c.LinePoints({"front", {1, 10, 100}, {1000, 100, 10}, "#000"});
  double x0, x1, y0, y1;
  c.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_DOUBLE_EQ(x0, 1);
  EXPECT_DOUBLE_EQ(x1, 100);
  EXPECT_NEAR(c.PixelX(10) - c.PixelX(1), c.PixelX(100) - c.PixelX(10), 1e-9);
  EXPECT_NEAR(c.PixelY(100) - c.PixelY(1000), c.PixelY(10) - c.PixelY(100), 1e-9);
  const std::string svg = c.Svg();
  EXPECT_NE(svg.find(">1000</text>"), std::string::npos);
}

TEST(Chart, StackedPanelsShareOneDocument) {
  Chart a({.title = "curve", .height_px = 300}), b({.title = "residuals", .height_px = 160, .zero_line = true});
  a.Line({"fit", {0, 1}, {0, 1}, "#000"});
  b.Points({"", {0, 1}, {-0.01, 0.02}, "#000"});
  const std::string svg = Stack({&a, &b});
  EXPECT_NE(svg.find("height=\"460.00\""), std::string::npos);
  EXPECT_NE(svg.find("translate(0.00,300.00)"), std::string::npos);
  EXPECT_EQ(Count(svg, "<svg"), 1);
}

TEST(Chart, BarsForHistogramsAndTornadoCharts) {
  Chart h({.title = "histogram"});
  h.Bars({.label = "count", .at = {1, 2, 3}, .value = {4, 7, 2}, .thickness = 1.0});
  double x0, x1, y0, y1;
  h.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_LE(x0, 0.5);
  EXPECT_GE(x1, 3.5);
  EXPECT_DOUBLE_EQ(y0, 0);
  Chart t({.title = "tornado"});
  t.Bars({.label = "low", .at = {1, 2}, .value = {-3, -1}, .colour = "#1f77b4", .horizontal = true});
  t.Bars({.label = "high", .at = {1, 2}, .value = {2, 4}, .colour = "#d62728", .horizontal = true});
  t.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_LE(x0, -3);
  EXPECT_GE(x1, 4);
  EXPECT_EQ(Count(t.Svg(), "<rect x="), 4 + 1 + 1 + 2);  // bars, clip area, frame, legend swatches
}

TEST(Heatmap, TicksAtCellCentresAndAColourBar) {
  Heatmap m({.title = "max error", .x_label = "f (Hz)", .y_label = "A (mm)", .colour_label = "max |error| (%)"},
            {9, 10, 11, 12, 13}, {3, 4, 5});
  for (std::size_t i = 0; i < 5; ++i)
    for (std::size_t j = 0; j < 3; ++j) m.Set(i, j, 0.3 * double(i + j));
  const std::string svg = m.Svg();
  // Tick label "11" centred on the middle column.
  std::smatch s;
  ASSERT_TRUE(std::regex_search(svg, s, std::regex(R"re(<text x="([0-9.]+)" y="[0-9.]+" font-size="11" text-anchor="middle">11</text>)re")));
  EXPECT_NEAR(std::stod(s[1]), m.CellCentreX(2), 0.01);
  const double cell = m.CellCentreX(1) - m.CellCentreX(0);
  EXPECT_NEAR(m.CellCentreX(0) - Heatmap::kLeft, cell / 2, 1e-9);  // half a cell from the edge
  // Colour scale: from 0 to a nice maximum >= 1.8; low values light, high values dark.
  double lo, hi;
  m.ColourRange(&lo, &hi);
  EXPECT_EQ(lo, 0);
  EXPECT_GE(hi, 1.8);
  EXPECT_EQ(m.ColourOf(lo), "#ffffcc");
  EXPECT_EQ(m.ColourOf(hi), "#bd0026");
  EXPECT_EQ(m.ColourOf(NAN), "#dddddd");
  EXPECT_NE(svg.find("max |error| (%)"), std::string::npos);  // colour bar label
  EXPECT_GE(Count(svg, "<rect"), 15 + 40);                    // cells + colour bar slices
  EXPECT_NE(svg.find(">1.20</text>"), std::string::npos);     // cell text
}

namespace {
// The numeric tick labels of an SVG: text elements right of / under the axes
// that parse fully as numbers, with their x pixel.
std::vector<std::pair<double, double>> NumericLabels(const std::string& svg, const std::string& anchor) {
  std::vector<std::pair<double, double>> out;
  const std::regex re("<text x=\"([0-9.]+)\" y=\"[0-9.]+\" font-size=\"11\" text-anchor=\"" + anchor + "\">([-0-9.e]+)</text>");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back({std::stod((*it)[1]), std::stod((*it)[2])});
  return out;
}
// 1, 2 or 5 × 10^n, to the precision of a difference of printed labels.
bool IsNiceStep(double step) {
  const double m = step / std::pow(10.0, std::floor(std::log10(step) + 1e-6));
  for (double c : {1.0, 2.0, 5.0, 10.0})
    if (std::fabs(m - c) < 1e-6 * c) return true;
  return false;
}
}  // namespace

// The tick chooser picks round numbers for any data range: the labels an axis
// prints are evenly spaced multiples of 1, 2 or 5 × 10^n, at most 12 of them,
// never repeated, with no more decimals than the step needs.
TEST(Ticks, ChartAxesPrintNiceNumbersForAwkwardRanges) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-5, 5), e(-4, 3);
  for (int k = 0; k < 300; ++k) {
    const double lo = u(rng) * std::pow(10.0, e(rng)), w = std::pow(10.0, e(rng)) * (1 + u(rng) / 6);
    Chart c({.title = "t"});
    c.Points({"", {0, 1}, {lo, lo + w}, "#000"});
    const auto labels = NumericLabels(c.Svg(), "end");  // y tick labels
    ASSERT_GE(labels.size(), 3u) << lo << " " << w;
    ASSERT_LE(labels.size(), 13u) << lo << " " << w;
    const double step = labels[0].second - labels[1].second;  // drawn bottom to top: values rise
    EXPECT_TRUE(IsNiceStep(std::fabs(step))) << lo << " " << w << " step " << step;
    for (std::size_t i = 1; i < labels.size(); ++i) {
      EXPECT_NEAR(labels[i].second - labels[i - 1].second, -step, 1e-6 * std::fabs(step) + 1e-12 * std::fabs(lo)) << lo << " " << w;
      EXPECT_NE(labels[i].second, labels[i - 1].second);
    }
  }
  EXPECT_EQ(FormatTick(3.5, 0.5), "3.5");
  EXPECT_EQ(FormatTick(10, 0.5), "10.0");
}

// Every band is in the legend: a band sharing its line's label shares one
// entry whose swatch has the band's colour; a band of its own label gets its
// own entry; outline bands (opacity 0) get an unfilled swatch.
TEST(Chart, LegendListsEveryBandInItsOwnColour) {
  Chart c({.title = "curves"});
  std::vector<double> x = {0.2, 1.0, 1.8};
  for (int a = 0; a < 4; ++a) {
    const std::string label = "A = " + std::to_string(3 + a) + " mm";
    c.Band({x, {1.0 + a, 2.0 + a, 3.0 + a}, {1.2 + a, 2.2 + a, 3.2 + a}, Colour(a), label});
    c.Line({label, x, {1.1 + a, 2.1 + a, 3.1 + a}, Colour(a)});
  }
  c.Band({x, {0, 0, 0}, {0.1, 0.1, 0.1}, "#777777", "band alone", 0.0});
  c.LegendNote("shaded: 95 % prediction band");
  const auto e = c.LegendEntries();
  ASSERT_EQ(e.size(), 5u);
  const std::string svg = c.Svg();
  const double right = c.PixelX(1.8);
  for (int a = 0; a < 4; ++a) {
    EXPECT_EQ(e[std::size_t(a)].second, Colour(a));
    EXPECT_EQ(c.LegendColours(e[std::size_t(a)].first), std::vector<std::string>{Colour(a)});
    // The swatch: a rect right of the plot area, filled with the band's colour, a line across it.
    std::smatch m;
    ASSERT_TRUE(std::regex_search(svg, m, std::regex("<rect x=\"([0-9.]+)\"[^>]*width=\"18\" height=\"12\" fill=\"" + Colour(a) +
                                                     "\" fill-opacity=\"0.25\"")))
        << a;
    EXPECT_GT(std::stod(m[1]), right);
    EXPECT_TRUE(std::regex_search(svg, std::regex("<line x1=\"" + std::string(m[1]) + "\"[^>]*stroke=\"" + Colour(a) + "\"")))
        << a;
  }
  EXPECT_EQ(e[4].first, "band alone");
  EXPECT_NE(svg.find("height=\"12\" fill=\"#777777\" fill-opacity=\"0\""), std::string::npos);
  EXPECT_NE(svg.find(">shaded: 95 % prediction band</text>"), std::string::npos);
  // Outline bands are two edge lines, not a filled polygon.
  EXPECT_EQ(Count(svg, "<polygon"), 4);
  // A legend width set alike on panels lines their plot areas up.
  Chart d({.title = "other"});
  d.Line({"x", x, x, "#000"});
  d.SetLegendWidth(c.LegendWidth());
  EXPECT_DOUBLE_EQ(d.LegendWidth(), c.LegendWidth());
}

TEST(Chart, GridLaysOutSmallMultiples) {
  Chart a({.title = "A = 3 mm", .width_px = 400, .height_px = 300}), b({.title = "A = 4 mm", .width_px = 400, .height_px = 300}),
      c({.title = "A = 5 mm", .width_px = 400, .height_px = 300});
  for (Chart* p : {&a, &b, &c}) p->Line({"9 Hz", {1, 2}, {1, 2}, "#000"});
  const std::string svg = Grid({&a, &b, &c}, 2, "scatter");
  EXPECT_NE(svg.find("width=\"800.00\" height=\"630.00\""), std::string::npos);
  EXPECT_NE(svg.find("translate(400.00,30.00)"), std::string::npos);
  EXPECT_NE(svg.find("translate(0.00,330.00)"), std::string::npos);
  EXPECT_NE(svg.find(">scatter</text>"), std::string::npos);
  EXPECT_EQ(Count(svg, "<svg"), 1);
}

// A field on a fine mesh: nice ticks instead of one label per cell (which
// overlapped as "10.210.410.6"), marks at their data positions with a legend,
// and a log colour scale whose ends say what lies beyond them.
TEST(Heatmap, NumericAxesMarksAndALogColourScale) {
  std::vector<double> f, a;
  for (int i = 0; i < 41; ++i) f.push_back(9 + 4.0 * i / 40), a.push_back(3 + 2.0 * i / 40);
  Heatmap m({.title = "estimate", .x_label = "f (Hz)", .y_label = "A (mm)", .colour_label = "estimate (%)",
             .width_px = 680, .height_px = 460, .v_min = 0.01, .v_max = 10.0, .cell_format = "",
             .numeric_axes = true, .cell_gap_px = 0, .log_colour = true},
            f, a);
  for (std::size_t i = 0; i < 41; ++i)
    for (std::size_t j = 0; j < 41; ++j) m.Set(i, j, i == 0 && j == 0 ? 0.0 : 0.02 * double(i + j));
  m.Marks({.label = "calibrated setting", .x = {9, 9.5, 13}, .y = {3, 3.5, 5}});
  m.Marks({.label = "adversarial setting", .x = {10.4}, .y = {3.15}, .shape = "diamond", .colour = "#1f77b4"});
  const std::string svg = m.Svg();
  const auto xl = NumericLabels(svg, "middle");
  ASSERT_GE(xl.size(), 4u);
  ASSERT_LE(xl.size(), 12u);
  const double step = xl[1].second - xl[0].second;
  EXPECT_TRUE(IsNiceStep(step)) << step;
  for (std::size_t i = 1; i < xl.size(); ++i) {
    EXPECT_NEAR(xl[i].second - xl[i - 1].second, step, 1e-9);
    EXPECT_GT(xl[i].first - xl[i - 1].first, 40.0);  // room for a label each
    EXPECT_NEAR(xl[i].first, m.PixelX(xl[i].second), 0.01);
  }
  // Marks at their values: 9.5 Hz sits on the mesh column of 9.5 Hz.
  EXPECT_NEAR(m.PixelX(9.5), m.CellCentreX(5), 1e-9);
  EXPECT_NEAR(m.PixelY(3.5), m.CellCentreY(10), 1e-9);
  EXPECT_TRUE(std::regex_search(svg, std::regex("<circle cx=\"" + std::to_string(m.CellCentreX(5)).substr(0, 5))));
  EXPECT_NE(svg.find(">calibrated setting</text>"), std::string::npos);
  EXPECT_NE(svg.find(">adversarial setting</text>"), std::string::npos);
  EXPECT_GT(m.CellCentreY(40), Heatmap::kTop + Heatmap::kLegendRow);  // the legend row sits above the cells
  // Log scale: a decade is the same step of colour anywhere; at and below v_min the lowest colour.
  EXPECT_EQ(m.ColourOf(0.01), "#ffffcc");
  EXPECT_EQ(m.ColourOf(0.0), "#ffffcc");
  EXPECT_EQ(m.ColourOf(10.0), "#bd0026");
  EXPECT_EQ(m.ColourOf(50.0), "#bd0026");
  EXPECT_EQ(m.ColourOf(std::sqrt(0.01 * 10.0)), "#fd8d3c");  // half way in log: the middle stop
  EXPECT_NE(svg.find(">≤ 0.01</text>"), std::string::npos);      // data below the scale's end
  EXPECT_NE(svg.find(">1</text>"), std::string::npos);           // decade ticks on the bar
  EXPECT_EQ(svg.find("stroke=\"#fff\" stroke-width=\"1.50\""), std::string::npos);  // no cell gaps in a field
}

TEST(Chart, CategoryAxisLabelsRowsAndWidensTheLeftMargin) {
  // A signed tornado: one row per input, bars left or right of zero.
  const std::string longest = "a rather long input name (r.xchain.xdiff.r2)";
  Chart c({.title = "t", .x_label = "signed share (%)", .legend = false, .y_categories = {"short", longest, "mid name"}});
  c.Bars({.label = "grows", .at = {1}, .value = {20}, .colour = "#d62728", .horizontal = true});
  c.Bars({.label = "falls", .at = {0, 2}, .value = {-5, -30}, .colour = "#1f77b4", .horizontal = true});
  double x0, x1, y0, y1;
  c.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_DOUBLE_EQ(y0, -0.5);  // half a row beyond the first and last category
  EXPECT_DOUBLE_EQ(y1, 2.5);
  EXPECT_LE(x0, -30);
  EXPECT_GE(x1, 20);
  EXPECT_GT(c.LeftMargin(), Chart::kLeft);
  // The longest label fits left of the plot (its estimated width at 11 px).
  EXPECT_GE(c.LeftMargin(), double(longest.size()) * 11 * 0.58);
  EXPECT_DOUBLE_EQ(c.PixelX(x0), c.LeftMargin());
  const std::string svg = c.Svg();
  for (const char* label : {"short", "mid name"}) EXPECT_NE(svg.find(std::string(">") + label + "</text>"), std::string::npos);
  // Row k at y = k: row 0 is the lowest on the page.
  EXPECT_GT(c.PixelY(0), c.PixelY(2));
  // No numeric y tick labels: the only right-anchored texts are the 3 categories.
  EXPECT_EQ(Count(svg, "text-anchor=\"end\""), 3);
  // Bars on both sides of zero: the positive one starts at x = 0, the negative ones end there.
  const std::regex bar("<rect x=\"([-0-9.]+)\" y=\"[-0-9.]+\" width=\"([0-9.]+)\" height=\"[0-9.]+\" fill=\"(#[0-9a-f]+)\"");
  int right = 0, left = 0;
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), bar); it != std::sregex_iterator(); ++it) {
    const double x = std::stod((*it)[1]), w = std::stod((*it)[2]);
    if ((*it)[3] == "#d62728") {
      ++right;
      EXPECT_NEAR(x, c.PixelX(0), 0.01);
    }
    if ((*it)[3] == "#1f77b4") {
      ++left;
      EXPECT_NEAR(x + w, c.PixelX(0), 0.02);
    }
  }
  EXPECT_EQ(right, 1);
  EXPECT_EQ(left, 2);
}

TEST(Chart, NotesBelowAndAnnotationsAreDrawnUnclipped) {
  Chart plain({.title = "t", .x_label = "x"});
  Chart c({.title = "t", .x_label = "x", .notes_below = {"first note", "second & last"}});
  for (Chart* k : {&plain, &c}) k->Line({"", {0, 1}, {0, 1}});
  // Two note lines raise the plot's bottom by two line heights.
  EXPECT_DOUBLE_EQ(c.BottomMargin(), Chart::kBottom + 2 * Chart::kNoteLine);
  EXPECT_DOUBLE_EQ(plain.BottomMargin(), Chart::kBottom);
  double x0, x1, y0, y1;
  c.Ranges(&x0, &x1, &y0, &y1);
  plain.Ranges(&x0, &x1, &y0, &y1);
  EXPECT_DOUBLE_EQ(c.PixelY(y0), c.height_px() - Chart::kBottom - 2 * Chart::kNoteLine);
  c.Annotate({.x = 1, .y = 1, .text = "+24.8 %", .anchor = "start", .dx_px = 4});
  const std::string svg = c.Svg();
  EXPECT_NE(svg.find("first note"), std::string::npos);
  EXPECT_NE(svg.find("second &amp; last"), std::string::npos);
  // The annotation comes after the clipped data group is closed.
  const std::size_t at = svg.find("+24.8 %"), clip_end = svg.find("</g>");
  ASSERT_NE(at, std::string::npos);
  EXPECT_GT(at, clip_end);
  char x[32];
  std::snprintf(x, sizeof x, "x=\"%.2f\"", c.PixelX(1) + 4);
  EXPECT_NE(svg.find(x), std::string::npos) << x;
  // Without notes the x label sits where it always did (the calibration plots are unchanged).
  EXPECT_NE(plain.Svg().find("y=\"" + std::to_string(int(plain.height_px() - 10)) + ".00\""), std::string::npos);
}
