#include "contact.h"

namespace seedsim::dem {

HertzImpact HertzElasticImpact(double e_star, double r_star, double m_star, double v) {
  // Energy balance: ½ m v² = (8/15) E* sqrt(R*) δ_max^{5/2}.
  HertzImpact h;
  h.max_overlap = std::pow(15.0 * m_star * v * v / (16.0 * e_star * std::sqrt(r_star)), 0.4);
  h.peak_force = (4.0 / 3.0) * e_star * std::sqrt(r_star) * std::pow(h.max_overlap, 1.5);
  // t_c = 2 ∫0^1 dx / sqrt(1 − x^{5/2}) · δ_max / v = 2.9432 δ_max / v.
  h.duration = 2.0 * 1.4716 * h.max_overlap / v;
  return h;
}

}  // namespace seedsim::dem
