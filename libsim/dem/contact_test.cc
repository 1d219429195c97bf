// Single-contact physics of the Hertz–Mindlin law against closed-form theory.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "dem/clump.h"
#include "dem/contact.h"
#include "dem/dem_world.h"

namespace seedsim::dem {
namespace {

TEST(Materials, PairConstantsMatchNotes) {
  const PairLaw ss = SeedSeedLaw(), st = SeedTrayLaw();
  EXPECT_NEAR(ss.e_star, 200e6, 0.5e6);
  EXPECT_NEAR(st.e_star, 398e6, 1e6);
  EXPECT_NEAR(ss.g_star, 42.9e6, 0.1e6);
  EXPECT_NEAR(st.g_star, 85.3e6, 0.1e6);
  EXPECT_NEAR(ss.beta, -0.266, 0.001);
  EXPECT_NEAR(st.beta, -0.228, 0.001);
  EXPECT_NEAR(RayleighTime(1e-3, SeedMaterial()), 9.2e-6, 0.05e-6);
}

struct DropResult {
  double contact_time = 0, peak = 0, v_out = 0;
};

// A lone sphere (radius r, seed density) hits the still tray at speed v; no gravity.
DropResult Drop(double r, double v, double e, bool clip, double dt_fraction = 0.05) {
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = 0.02;
  cfg.gravity = 0;
  cfg.dt_fraction = dt_fraction;
  cfg.seed_tray = MakePairLaw(SeedMaterial(), TrayMaterial(), 0.32, e);
  cfg.clip_tensile = clip;
  World w(cfg);
  const ClumpTemplate s = MakeSphere(r, SeedMaterial().density);
  const double p[3] = {0.01, 0.01, r + 2e-6}, q[4] = {1, 0, 0, 0}, vel[3] = {0, 0, -v};
  w.AddBody(s, p, q, vel);
  const double dt = w.dt();
  DropResult d;
  bool touched = false;
  for (long k = 0; k < 2000000; ++k) {
    w.Step();
    const double f = w.last_floor_force();
    if (f != 0) {
      touched = true;
      d.contact_time += dt;
      d.peak = std::max(d.peak, f);
    } else if (touched) {
      break;
    }
  }
  double vv[3];
  w.BodyVelocity(0, vv);
  d.v_out = vv[2];
  return d;
}

TEST(Contact, ElasticImpactMatchesHertzTheory) {
  for (double v : {0.2, 0.8}) {
    const double r = 1.05e-3;
    const ClumpTemplate s = MakeSphere(r, SeedMaterial().density);
    const DropResult d = Drop(r, v, 1.0, false);
    const HertzImpact h = HertzElasticImpact(SeedTrayLaw().e_star, r, s.mass, v);
    EXPECT_NEAR(d.contact_time / h.duration, 1.0, 0.02) << "v=" << v;
    EXPECT_NEAR(d.peak / h.peak_force, 1.0, 0.01) << "v=" << v;
    EXPECT_NEAR(d.v_out / v, 1.0, 0.002) << "v=" << v;
    std::printf("elastic v=%.1f: t_c %.2f us (Hertz %.2f), peak %.4f N (Hertz %.4f), e %.5f\n", v,
                d.contact_time * 1e6, h.duration * 1e6, d.peak, h.peak_force, d.v_out / v);
  }
}

TEST(Contact, DampedRestitutionReproducesInputWithTensileForceKept) {
  for (double e : {0.48, 0.42}) {
    for (double v : {0.2, 0.8}) {
      const DropResult d = Drop(1.05e-3, v, e, false);
      std::printf("damped e_in=%.2f v=%.1f: e_out %.4f\n", e, v, d.v_out / v);
      EXPECT_NEAR(d.v_out / v / e, 1.0, 0.03) << "e=" << e << " v=" << v;
    }
  }
}

TEST(Contact, ClippingTensileForceWouldRaiseRestitution) {
  // The documented alternative we do NOT use: clipping F_n ≥ 0 raises e noticeably.
  const double e = 0.48;
  const DropResult kept = Drop(1.05e-3, 0.5, e, false);
  const DropResult clipped = Drop(1.05e-3, 0.5, e, true);
  std::printf("e_in 0.48: kept %.4f, clipped %.4f\n", kept.v_out / 0.5, clipped.v_out / 0.5);
  EXPECT_GT(clipped.v_out / 0.5, kept.v_out / 0.5 + 0.03);
}

TEST(Contact, SeedSeedHeadOnRestitution) {
  // Two equal spheres, head on, relative speed 0.6 m/s: e = 0.42.
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = 0.02;
  cfg.gravity = 0;
  cfg.dt_fraction = 0.05;
  World w(cfg);
  const double r = 1.05e-3;
  const ClumpTemplate s = MakeSphere(r, SeedMaterial().density);
  const double q[4] = {1, 0, 0, 0};
  const double p1[3] = {0.01 - r - 1e-6, 0.01, 0.005}, v1[3] = {0.3, 0, 0};
  const double p2[3] = {0.01 + r + 1e-6, 0.01, 0.005}, v2[3] = {-0.3, 0, 0};
  w.AddBody(s, p1, q, v1);
  w.AddBody(s, p2, q, v2);
  w.Run(static_cast<long>(4e-4 / w.dt()));
  double a[3], b[3];
  w.BodyVelocity(0, a);
  w.BodyVelocity(1, b);
  EXPECT_NEAR((b[0] - a[0]) / 0.6 / 0.42, 1.0, 0.03);
  EXPECT_NEAR(a[0] + b[0], 0.0, 1e-12);  // momentum
}

TEST(Contact, CoulombLimitOnSlidingSphere) {
  // A sphere pressed on the tray by gravity and sliding: deceleration μ g (no rolling
  // yet during the first instants is not required; check long-run: sliding → rolling
  // at v = 5/7 v0 for a solid sphere).
  WorldConfig cfg;
  cfg.patch_x = cfg.patch_y = 0.02;
  cfg.dt_fraction = 0.1;
  World w(cfg);
  const double r = 1.05e-3;
  const ClumpTemplate s = MakeSphere(r, SeedMaterial().density);
  const double sag = std::pow(s.mass * 9.81 / (4.0 / 3.0 * SeedTrayLaw().e_star * std::sqrt(r)), 2.0 / 3.0);
  const double q[4] = {1, 0, 0, 0}, p[3] = {0.01, 0.01, r - sag}, v[3] = {0.1, 0, 0};
  w.AddBody(s, p, q, v);
  // Let the normal contact settle for a moment while sliding.
  const double t_slide = 0.1 / (0.32 * 9.81) * 2.0 / 7.0;  // time to reach rolling
  w.Run(static_cast<long>(0.5 * t_slide / w.dt()));
  double vv[3];
  w.BodyVelocity(0, vv);
  // Half way through the sliding phase: v = v0 − μ g t.
  EXPECT_NEAR(vv[0], 0.1 - 0.32 * 9.81 * 0.5 * t_slide, 0.004);
  w.Run(static_cast<long>(2.0 * t_slide / w.dt()));
  w.BodyVelocity(0, vv);
  EXPECT_NEAR(vv[0], 0.1 * 5.0 / 7.0, 0.003);
}

TEST(World, RefusesUnstableTimeStep) {
  WorldConfig cfg;
  cfg.dt_fraction = 1.2;
  World w(cfg);
  const double p[3] = {0.01, 0.01, 0.005}, q[4] = {1, 0, 0, 0};
  w.AddBody(MakeClump(SeedType(1), 5), p, q);
  EXPECT_THROW(w.dt(), std::invalid_argument);
  WorldConfig ok;
  World w2(ok);
  w2.AddBody(MakeClump(SeedType(1), 5), p, q);
  EXPECT_NEAR(w2.dt() / w2.RayleighLimit(), 0.2, 1e-12);
}

}  // namespace
}  // namespace seedsim::dem
