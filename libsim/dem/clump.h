// seedsim::dem — multi-sphere (clump) approximation of a triaxial-ellipsoid seed.
//
// Body frame: the ellipsoid's principal axes, x along the longest semi-axis a,
// y along b, z along c (a ≥ b ≥ c); the origin is the ellipsoid's centre, which
// is also the clump's centre of mass.
//
// Sub-spheres (n ≥ 2): centres evenly spaced on the long axis in [−L, L]; the
// radius of the sphere at x is the equal-area radius of the ellipsoid's cross
// section there, r(x) = sqrt(b c) sqrt(1 − x²/a²); L is chosen so the end
// spheres reach the tips (L + r(L) = a). Neighbouring spheres overlap.
//
// Mass and inertia: those of the solid ellipsoid, analytically,
//   m = ρ (4/3) π a b c,  I = (m/5) diag(b²+c², a²+c², a²+b²),
// NOT those of the union of spheres. The sub-spheres are contact geometry only,
// so their mutual overlaps are irrelevant (no double counting, no Monte-Carlo
// volume integration) and the clump's dynamics equal the ellipsoid's.
//
// n = 1: a single sphere of the ellipsoid's volume (radius (abc)^{1/3}), with
// the ellipsoid's mass and the sphere's isotropic inertia (2/5) m r², so runs
// can be compared with sphere-only DEM codes.
#pragma once

#include <string>
#include <vector>

namespace seedsim::dem {

struct SeedShape {
  double a, b, c;     // semi-axes, m (a ≥ b ≥ c)
  double density;     // kg/m^3
  double Volume() const;
  double Mass() const;
};

// Seed #1 (3.75×1.60×1.05 mm) or seed #2 (2.85×1.55×1.35 mm), ρ = 1080 kg/m³.
SeedShape SeedType(int type);

struct ClumpTemplate {
  double mass = 0;
  double inertia[3] = {0, 0, 0};       // principal moments in the body frame
  std::vector<double> ox, oy, oz, r;   // sub-sphere centres (body frame) and radii
  double bounding_radius = 0;          // max |o| + r
  double min_radius() const;
  double max_radius() const;
  int size() const { return static_cast<int>(r.size()); }
};

ClumpTemplate MakeClump(const SeedShape& shape, int n_spheres);
// A plain sphere (for tests): radius r, density rho.
ClumpTemplate MakeSphere(double radius, double density);

}  // namespace seedsim::dem
