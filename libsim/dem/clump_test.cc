// Clump geometry and mass properties against the triaxial ellipsoid.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/clump.h"
#include "dem/materials.h"
#include "dem/rng.h"

namespace seedsim::dem {
namespace {

// Independent Monte-Carlo estimate of the solid ellipsoid's mass and principal inertia.
void EllipsoidMc(const SeedShape& s, double* mass, double I[3]) {
  Rng rng(7);
  const long n = 400000;
  double in = 0, jx = 0, jy = 0, jz = 0;
  for (long k = 0; k < n; ++k) {
    const double x = (2 * rng.Uniform() - 1) * s.a, y = (2 * rng.Uniform() - 1) * s.b,
                 z = (2 * rng.Uniform() - 1) * s.c;
    if (x * x / (s.a * s.a) + y * y / (s.b * s.b) + z * z / (s.c * s.c) > 1) continue;
    in += 1;
    jx += y * y + z * z;
    jy += x * x + z * z;
    jz += x * x + y * y;
  }
  const double box = 8 * s.a * s.b * s.c, dm = s.density * box / n;
  *mass = in * dm;
  I[0] = jx * dm;
  I[1] = jy * dm;
  I[2] = jz * dm;
}

TEST(Clump, MassAndInertiaMatchEllipsoid) {
  for (int type : {1, 2}) {
    const SeedShape s = SeedType(type);
    double m, I[3];
    EllipsoidMc(s, &m, I);
    for (int n : {1, 3, 5, 7}) {
      const ClumpTemplate c = MakeClump(s, n);
      EXPECT_NEAR(c.mass / m, 1.0, 0.01) << type << "/" << n;
      if (n == 1) {
        // Single sphere: isotropic, of the ellipsoid's volume.
        EXPECT_NEAR(c.r[0], std::cbrt(s.a * s.b * s.c), 1e-12);
        EXPECT_DOUBLE_EQ(c.inertia[0], c.inertia[2]);
        continue;
      }
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(c.inertia[k] / I[k], 1.0, 0.015) << type << "/" << n << " axis " << k;
    }
  }
  // Table 1 masses (28.2 mg, 26.5 mg) within 2 % of the ellipsoids'.
  EXPECT_NEAR(SeedType(1).Mass() / 28.2e-6, 1.0, 0.02);
  EXPECT_NEAR(SeedType(2).Mass() / 26.5e-6, 1.0, 0.02);
}

TEST(Clump, GeometryApproximatesEllipsoid) {
  for (int type : {1, 2}) {
    const SeedShape s = SeedType(type);
    const ClumpTemplate c = MakeClump(s, 5);
    ASSERT_EQ(c.size(), 5);
    // Tips reach the long semi-axis; symmetric about the centre (COM at origin).
    EXPECT_NEAR(c.ox.back() + c.r.back(), s.a, 1e-9);
    EXPECT_NEAR(c.ox.front() - c.r.front(), -s.a, 1e-9);
    double sx = 0;
    for (int k = 0; k < 5; ++k) sx += c.ox[k];
    EXPECT_NEAR(sx, 0, 1e-15);
    // Union volume of the spheres (Monte Carlo) within 20 % of the ellipsoid's,
    // and the spheres never poke out past the ellipsoid's bounding box in x.
    Rng rng(3);
    const double bx = s.a, by = c.max_radius(), bz = c.max_radius();
    long in = 0, n = 200000;
    for (long k = 0; k < n; ++k) {
      const double x = (2 * rng.Uniform() - 1) * bx, y = (2 * rng.Uniform() - 1) * by, z = (2 * rng.Uniform() - 1) * bz;
      for (int m = 0; m < 5; ++m) {
        const double dx = x - c.ox[m];
        if (dx * dx + y * y + z * z < c.r[m] * c.r[m]) {
          ++in;
          break;
        }
      }
    }
    const double v = 8 * bx * by * bz * in / n;
    EXPECT_NEAR(v / s.Volume(), 1.0, 0.2) << "type " << type;
  }
}

TEST(Clump, RejectsBadInput) {
  EXPECT_THROW(SeedType(3), std::invalid_argument);
  EXPECT_THROW(MakeClump(SeedType(1), 0), std::invalid_argument);
}

}  // namespace
}  // namespace seedsim::dem
