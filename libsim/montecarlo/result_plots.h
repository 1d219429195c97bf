// seedsim::montecarlo — the SVG plots of a Monte Carlo result, drawn with
// libsim/plot (the chart writer the calibration report uses):
//  - histogram.svg: the worst error per instrument, one panel per mode, each
//    on its own axis (nominal and factory errors differ by orders of
//    magnitude), the spec limit marked;
//  - yield_vs_spec.svg: the share of instruments within a spec against the
//    spec (the empirical CDF of the worst error, failed samples never pass),
//    one panel per mode, with a pointwise 95 % Wilson band and the yield at
//    the spec marked;
//  - tornado_<mode>.svg: signed contributions, bars left of zero when the
//    error falls as the input grows, right when it grows; the noise floor as
//    dashed lines; inputs by stage and part (input_names.h).
// Every error in % of reading. Thread-safety: pure functions.
#pragma once

#include <string>
#include <vector>

#include "montecarlo/result_stats.h"

namespace seedsim::montecarlo {

std::string HistogramSvg(const std::vector<YieldStats>& modes, double spec_pct);
std::string YieldVsSpecSvg(const std::vector<YieldStats>& modes, double spec_pct);

struct TornadoChart {
  std::string title;
  std::string axis;                        // what the bars measure, under the x axis
  std::vector<std::pair<std::string, double>> rows;  // (input label, signed share as a fraction), any order
  double noise_floor = 0;                  // share below which an input cannot be told from zero; 0: none drawn
  std::vector<std::string> notes;          // sentences under the axis
  std::size_t max_rows = 12;               // the largest |share| shown
};
std::string TornadoSvg(const TornadoChart& chart);

}  // namespace seedsim::montecarlo
