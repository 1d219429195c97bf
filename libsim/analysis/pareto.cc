#include "analysis/pareto.h"

namespace seedsim::analysis {

std::vector<bool> ParetoFront(const std::vector<ParetoPoint>& p) {
  std::vector<bool> front(p.size(), true);
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = 0; j < p.size() && front[i]; ++j)
      if (j != i && p[j].cost <= p[i].cost && p[j].error <= p[i].error &&
          (p[j].cost < p[i].cost || p[j].error < p[i].error))
        front[i] = false;
  return front;
}

}  // namespace seedsim::analysis
