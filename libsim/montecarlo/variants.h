// seedsim::montecarlo variants — design variants compared side by side.
//
// A Monte Carlo scene with [[variant]] entries (tolerance.h, Variant) runs its
// Monte Carlo once per variant, each into OUT/<name>/ (a complete run folder:
// results.sqlite, summary.json, report.md); WriteVariantComparison then puts
// the variants' summaries side by side in OUT/variants.md and
// OUT/variants.json: per mode the yield (with its 95 % interval), the error
// percentiles, and the dominant inputs (largest shares of the variance).
//
// Thread-safety: pure functions but for the files written.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace seedsim::montecarlo {

struct VariantResult {
  std::string name, bench_netlist, tables_label;
  std::vector<std::string> skipped;  // tolerance targets absent from this variant's bench
  nlohmann::json summary;            // the variant's summary.json
};

// The comparison as JSON ({"variants": [...], "modes": [...]}, each variant
// with per-mode yield_pct, yield_ci95_pct, error_p50/p95/max_pct and its
// `dominant` inputs, at most `top` of them) and as a Markdown report; both
// files are written to `dir` (created). Returns the JSON.
nlohmann::json WriteVariantComparison(const std::vector<VariantResult>& results, const std::string& dir, int top = 3);

}  // namespace seedsim::montecarlo
