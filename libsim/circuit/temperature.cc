#include "circuit/temperature.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace seedsim::circuit {

std::vector<std::string> TemperatureLines(double temperature_c) {
  if (!std::isfinite(temperature_c) || temperature_c < kMinTemperatureC || temperature_c > kMaxTemperatureC) {
    char msg[160];
    std::snprintf(msg, sizeof msg, "circuit temperature %g °C is outside %g..%g °C", temperature_c,
                  kMinTemperatureC, kMaxTemperatureC);
    throw std::invalid_argument(msg);
  }
  if (temperature_c == kNominalTemperatureC) return {};
  char card[64];
  std::snprintf(card, sizeof card, ".temp %.9g", temperature_c);
  return {card};
}

}  // namespace seedsim::circuit
