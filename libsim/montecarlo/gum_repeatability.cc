#include "montecarlo/gum_repeatability.h"

#include <cmath>
#include <limits>

#include <gsl/gsl_cdf.h>

#include "montecarlo/sample.h"

namespace seedsim::montecarlo {

int GumRepeatCount(const MonteCarloPlan& plan, const GumRepeatabilityOptions& options) {
  return plan.gum ? options.repeats : 0;
}

int GumFirstRepeatTask(const MonteCarloPlan& plan) { return 1 + 2 * int(plan.tolerances.size()); }

std::uint64_t GumTaskNoiseIndex(const MonteCarloPlan& plan, int task) {
  const int first = GumFirstRepeatTask(plan);
  return task < first ? kGumNoiseIndex : kGumNoiseIndex - 1 - std::uint64_t(task - first);
}

TypeA RepeatabilityFromOutputs(const std::vector<double>& y) {
  TypeA a;
  double s = 0;
  int n = 0;
  for (double v : y)
    if (!std::isnan(v)) s += v, ++n;
  if (n == 0) return a;
  a.mean = s / n;
  if (n < 2) return a;
  double ss = 0;
  for (double v : y)
    if (!std::isnan(v)) ss += (v - a.mean) * (v - a.mean);
  a.u = std::sqrt(ss / (n - 1));
  a.dof = n - 1;
  return a;
}

double WelchSatterthwaite(double uc, const std::vector<std::pair<double, double>>& u_and_dof) {
  double sum = 0;
  for (const auto& [u, nu] : u_and_dof)
    if (u > 0 && nu > 0 && std::isfinite(nu)) {
      const double r = u / uc;
      sum += r * r * r * r / nu;
    }
  return sum > 0 ? 1.0 / sum : std::numeric_limits<double>::infinity();
}

double EffectiveDof(double uc, double u_a, int dof_a) {
  if (!(u_a > 0) || dof_a <= 0) return std::numeric_limits<double>::infinity();
  return WelchSatterthwaite(uc, {{u_a, double(dof_a)}});
}

double CoverageFactor95(double dof) {
  if (!std::isfinite(dof) || dof > 1e7) return 1.959963984540054;
  return gsl_cdf_tdist_Pinv(0.975, dof);
}

double ReadingFloorV(const MonteCarloPlan& plan) { return plan.base.reading_method == "split" ? 0.01e-6 : 2e-6; }

}  // namespace seedsim::montecarlo
