// seedsim::analysis::ParetoFront — which (cost, error) points no other point
// beats on both: the trade-off curve of `seedsim bench`.
#pragma once

#include <vector>

namespace seedsim::analysis {

struct ParetoPoint {
  double cost;   // e.g. wall time, s (lower is better)
  double error;  // e.g. reading error, V (lower is better)
};

// front[i] is true when no point j has cost_j <= cost_i and error_j <= error_i
// with at least one strictly smaller. Equal points are both on the front.
std::vector<bool> ParetoFront(const std::vector<ParetoPoint>& points);

}  // namespace seedsim::analysis
