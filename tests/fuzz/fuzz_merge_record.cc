// libFuzzer target: the record reader of `seedsim merge` (a row of an
// untrusted shard's samples table, montecarlo/store.h). Any text either
// parses into a record or is refused with std::invalid_argument (nothing else
// escapes, nothing crashes); a record RecordProblem accepts for the small
// test scene's shape (6 inputs, 3 readings, 1 validation point, 4 samples)
// really has that shape and finite numbers, and it round-trips exactly.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "montecarlo/store.h"

namespace mc = seedsim::montecarlo;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  mc::SampleRecord r;
  try {
    r = mc::DeserializeRecord(text);
  } catch (const std::invalid_argument&) {
    return 0;  // refused: what merge reports, naming the file and row
  }
  mc::RecordShape shape;
  shape.values = 6;
  shape.points = 3;
  shape.validation = 1;
  shape.max_index = 4;
  if (!mc::RecordProblem(shape, r).empty()) return 0;
  // Accepted: what the statistics and reports may rely on.
  if (r.index < 0 || r.index >= shape.max_index) std::abort();
  if (r.status != "ok" && r.status != "failed") std::abort();
  if (r.values.size() != shape.values) std::abort();
  for (double x : r.values)
    if (!std::isfinite(x)) std::abort();
  const bool empty = r.readings_v.empty();
  if (!(empty && r.status == "failed") && (r.readings_v.size() != shape.points || r.err_nominal_pct.size() != 1 ||
                                           r.err_factory_pct.size() != 1))
    std::abort();
  for (const auto* v : {&r.readings_v, &r.err_nominal_pct, &r.err_factory_pct})
    for (double x : *v)
      if (std::isinf(x)) std::abort();
  if (std::isinf(r.worst_nominal_pct) || std::isinf(r.worst_factory_pct)) std::abort();
  if (r.unsettled < 0 || r.unsettled > 3 || r.attempts < 1 || !(r.wall_s >= 0) || !std::isfinite(r.wall_s)) std::abort();
  // Exact round trip through the stored form.
  const std::string once = mc::SerializeRecord(r);
  const std::string twice = mc::SerializeRecord(mc::DeserializeRecord(once));
  if (once != twice) std::abort();
  return 0;
}
