// seedsim::dem — Hertz–Mindlin (no slip) contact law, the kernel shared by
// sphere–sphere and sphere–tray contacts.
//
//   normal      F_n  = (4/3) E* sqrt(R*) δ^{3/2} + 2 sqrt(5/6) β sqrt(S_n m*) v_n,
//               S_n  = 2 E* sqrt(R* δ)
//   tangential  F_t  = −S_t ξ + 2 sqrt(5/6) β sqrt(S_t m*) v_t,  S_t = 8 G* sqrt(R* δ),
//               ξ the tangential spring (history), |S_t ξ| capped at μ max(F_n, 0)
//               (sliding: ξ is shortened to the cap and the dashpot is dropped)
//   rolling     M_r  = −μ_r R* max(F_n, 0) ω̂_rel   (optional, μ_r = 0 by default)
//
// Tensile force at the end of a damped contact: KEPT. While the spheres
// overlap (δ > 0) F_n is the elastic plus the dashpot term even when that sum
// is negative (the dashpot pulls while the spheres separate). The contact ends
// only when the overlap vanishes. This is what makes the β(e) relation
// reproduce the input restitution coefficient; clipping F_n at zero would
// raise the effective e (tested in contact_test.cc).
//
// v_n = v_rel · n with n pointing from body j to body i, v_rel = v_i − v_j at
// the contact point (so v_n < 0 while approaching; β < 0 makes the dashpot
// repulsive then).
#pragma once

#include <cmath>

#include "materials.h"

namespace seedsim::dem {

constexpr double kSqrt5over6x2 = 1.8257418583505538;  // 2 sqrt(5/6)

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

// Result of one contact evaluation.
struct ContactOut {
  double fn = 0;          // signed normal force magnitude along n (on i); < 0 = tensile
  double fx = 0, fy = 0, fz = 0;  // total force on i (normal + tangential)
};

// Evaluates the law for overlap delta > 0. (nx,ny,nz): unit normal j→i.
// (vx,vy,vz): relative velocity of i w.r.t. j at the contact point.
// xi: tangential spring of this contact (in/out). dt: time step.
// clip_tensile: if true, F_n < 0 is clipped to 0 (NOT the default; only for
// the test that shows why the tensile part is kept).
inline ContactOut HertzMindlin(const PairLaw& law, double delta, double r_star, double m_star,
                               double nx, double ny, double nz, double vx, double vy, double vz,
                               double* xi, double dt, bool clip_tensile = false) {
  ContactOut o;
  const double srd = std::sqrt(r_star * delta);
  const double sn = 2.0 * law.e_star * srd;
  const double vn = vx * nx + vy * ny + vz * nz;
  double fn = (2.0 / 3.0) * sn * delta + kSqrt5over6x2 * law.beta * std::sqrt(sn * m_star) * vn;
  if (clip_tensile && fn < 0) fn = 0;
  o.fn = fn;
  // Tangential relative velocity.
  const double tx = vx - vn * nx, ty = vy - vn * ny, tz = vz - vn * nz;
  // Keep the spring in the current tangent plane (project, keep its length).
  double x0 = xi[0], x1 = xi[1], x2 = xi[2];
  const double xn = x0 * nx + x1 * ny + x2 * nz;
  if (xn != 0.0) {
    const double old2 = x0 * x0 + x1 * x1 + x2 * x2;
    x0 -= xn * nx;
    x1 -= xn * ny;
    x2 -= xn * nz;
    const double new2 = x0 * x0 + x1 * x1 + x2 * x2;
    if (new2 > 0) {
      const double s = std::sqrt(old2 / new2);
      x0 *= s;
      x1 *= s;
      x2 *= s;
    }
  }
  x0 += tx * dt;
  x1 += ty * dt;
  x2 += tz * dt;
  const double st = 8.0 * law.g_star * srd;
  double ftx = -st * x0, fty = -st * x1, ftz = -st * x2;
  const double lim = law.friction * (fn > 0 ? fn : 0.0);
  const double fs2 = ftx * ftx + fty * fty + ftz * ftz;
  if (fs2 > lim * lim) {
    // Sliding: shorten the spring to the Coulomb cap, no tangential dashpot.
    if (fs2 > 0) {
      const double s = lim / std::sqrt(fs2);
      ftx *= s;
      fty *= s;
      ftz *= s;
      x0 *= s;
      x1 *= s;
      x2 *= s;
    }
  } else {
    const double ct = kSqrt5over6x2 * law.beta * std::sqrt(st * m_star);
    ftx += ct * tx;
    fty += ct * ty;
    ftz += ct * tz;
    // The dashpot may not push the total past the cap either.
    const double f2 = ftx * ftx + fty * fty + ftz * ftz;
    if (f2 > lim * lim && f2 > 0) {
      const double s = lim / std::sqrt(f2);
      ftx *= s;
      fty *= s;
      ftz *= s;
    }
  }
  xi[0] = x0;
  xi[1] = x1;
  xi[2] = x2;
  o.fx = fn * nx + ftx;
  o.fy = fn * ny + fty;
  o.fz = fn * nz + ftz;
  return o;
}

// Closed-form Hertz impact of a sphere (radius r_star, mass m_star) at normal
// speed v without damping: maximum overlap, peak force and contact duration.
struct HertzImpact {
  double max_overlap;
  double peak_force;
  double duration;
};
HertzImpact HertzElasticImpact(double e_star, double r_star, double m_star, double v);

}  // namespace seedsim::dem
