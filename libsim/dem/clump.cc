#include "clump.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "materials.h"

namespace seedsim::dem {

double SeedShape::Volume() const { return 4.0 / 3.0 * kPi * a * b * c; }
double SeedShape::Mass() const { return density * Volume(); }

SeedShape SeedType(int type) {
  const double rho = SeedMaterial().density;
  if (type == 1) return {3.75e-3, 1.60e-3, 1.05e-3, rho};
  if (type == 2) return {2.85e-3, 1.55e-3, 1.35e-3, rho};
  throw std::invalid_argument("seed type must be 1 or 2, got " + std::to_string(type));
}

double ClumpTemplate::min_radius() const { return *std::min_element(r.begin(), r.end()); }
double ClumpTemplate::max_radius() const { return *std::max_element(r.begin(), r.end()); }

ClumpTemplate MakeClump(const SeedShape& s, int n) {
  if (n < 1 || n > 64) throw std::invalid_argument("number of sub-spheres must be 1..64");
  if (!(s.a >= s.b && s.b >= s.c && s.c > 0)) throw std::invalid_argument("semi-axes must satisfy a >= b >= c > 0");
  ClumpTemplate t;
  t.mass = s.Mass();
  if (n == 1) {
    const double r = std::cbrt(s.a * s.b * s.c);
    t.ox = {0};
    t.oy = {0};
    t.oz = {0};
    t.r = {r};
    t.inertia[0] = t.inertia[1] = t.inertia[2] = 0.4 * t.mass * r * r;
    t.bounding_radius = r;
    return t;
  }
  t.inertia[0] = t.mass / 5 * (s.b * s.b + s.c * s.c);
  t.inertia[1] = t.mass / 5 * (s.a * s.a + s.c * s.c);
  t.inertia[2] = t.mass / 5 * (s.a * s.a + s.b * s.b);
  const double r0 = std::sqrt(s.b * s.c);
  auto rad = [&](double x) { return r0 * std::sqrt(std::max(0.0, 1 - (x / s.a) * (x / s.a))); };
  double lo = 0, hi = s.a;  // solve L + r(L) = a by bisection (monotone on [0,a])
  for (int k = 0; k < 200; ++k) {
    const double L = 0.5 * (lo + hi);
    (L + rad(L) > s.a ? hi : lo) = L;
  }
  const double L = 0.5 * (lo + hi);
  for (int i = 0; i < n; ++i) {
    const double x = -L + 2 * L * i / (n - 1);
    t.ox.push_back(x);
    t.oy.push_back(0);
    t.oz.push_back(0);
    t.r.push_back(rad(x));
    t.bounding_radius = std::max(t.bounding_radius, std::fabs(x) + rad(x));
  }
  return t;
}

ClumpTemplate MakeSphere(double radius, double density) {
  ClumpTemplate t;
  t.mass = density * 4.0 / 3.0 * kPi * radius * radius * radius;
  t.inertia[0] = t.inertia[1] = t.inertia[2] = 0.4 * t.mass * radius * radius;
  t.ox = {0};
  t.oy = {0};
  t.oz = {0};
  t.r = {radius};
  t.bounding_radius = radius;
  return t;
}

}  // namespace seedsim::dem
