// libFuzzer target: the committed-calibration reader. The input holds the
// two files, calibration.csv and global.csv, separated by the first NUL byte.
// A TableError is the expected answer to bad tables; an accepted table must
// answer Estimate with a number or a documented refusal.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "calibration/calibrate.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string all(reinterpret_cast<const char*>(data), size);
  const std::size_t cut = all.find('\0');
  const std::string cal = all.substr(0, cut), glob = cut == std::string::npos ? "" : all.substr(cut + 1);
  seedsim::calibration::CommittedCalibration c;
  try {
    c = seedsim::calibration::ParseCommittedCalibration(cal, glob);
  } catch (const seedsim::calibration::TableError&) {
    return 0;
  }
  for (int type : {1, 2})
    for (double reading : {2.9, 3.4, 4.2}) {
      try {
        std::string model;
        (void)c.Estimate(type, 11.0, 4.0, reading, &model);
        (void)c.Estimate(type, 10.5, 3.5, reading, &model);
      } catch (const std::domain_error&) {   // reading outside a flat curve's reach
      } catch (const std::runtime_error&) {  // no calibration for this seed type
      }
    }
  return 0;
}
