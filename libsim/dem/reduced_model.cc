#include "reduced_model.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "circuit/data_dir.h"
#include "clump.h"
#include "materials.h"
#include "rng.h"

namespace seedsim::dem {

namespace {
constexpr int kTransientCycles = 40;
// Share of the momentum withheld by the post-impact dip that arrives in the
// late hump; the rest goes into the landing impulse (through the balance
// factor). Structural constant read off the DEM waveforms (thick beds, 11 Hz).
constexpr double kHumpShare = 0.35;
constexpr double kTwoPi = 2 * kPi;

struct Event {
  double t_land;    // s (undelayed), impulse time
  double impulse;   // N s (before the balance factor)
  double t_off;     // s, end of the contact phase that follows (== t_land if none)
  double phi_takeoff;  // rad, the take-off phase of the flight that ends in this landing
};

// Steps of the landing search between exact evaluations of its sine (the
// rotation recurrence between them drifts by < 1e-12).
constexpr int kMarchResync = 256;
// Below this |h| the landing search decides a sign with the exact sine:
// above it, the recurrence's error (< 1e-12) cannot change the sign.
constexpr double kMarchExactBelow = 1e-9;
// The march's step, rad, and the steps of one coarse step (below).
constexpr double kMarchStep = kTwoPi / 2000;
constexpr int kCoarseSteps = 16;
constexpr int kCoarseTable = 4096;  // coarse grid points tabulated: 65,536 steps (~33 cycles of flight)

// The march's grid is b_1 = dth, b_{k+1} = b_k + dth in double precision (so
// its points carry the sums' rounding); this is b_{1 + 16 j}, j < kCoarseTable.
const std::array<double, kCoarseTable>& CoarseGrid() {
  static const std::array<double, kCoarseTable> grid = [] {
    std::array<double, kCoarseTable> g{};
    double b = kMarchStep;
    for (int j = 0; j < kCoarseTable; ++j) {
      g[j] = b;
      for (int i = 0; i < kCoarseSteps; ++i) b += kMarchStep;
    }
    return g;
  }();
  return grid;
}

// Completely inelastic bouncing ball, in phase φ = ωt. Returns events whose
// landing lies in [φ_from, φ_to).
//
// Each landing is the root of the ball's height over the plate,
// h(θ) = sin φ0 + θ cos φ0 − θ²/(2Γ) − sin(φ0 + θ), θ the time since take-off
// φ0: bracketed by the first point of the march's grid (steps of 2π/2000)
// where h <= 0, then bisected 60 times. Both are those of the plain march and
// bisection with the exact h, bit for bit, found with fewer evaluations:
//  - the march takes 16 steps at once where h exceeds (1 + 1/Γ) L²/8 (L the
//    16 steps' length) at both ends: |h''| <= 1 + 1/Γ, so h has no zero
//    between them, and every grid point skipped has h > 0;
//  - the bisection's midpoints farther than `tol` from the root r (found by
//    Newton's method within the bracket) are decided by the side of r they
//    lie on, where h is monotonic in the bracket (|h'| >= 0.05 throughout)
//    and |h| there exceeds h's rounding error 100 times over; the others by
//    h itself; once a midpoint equals an end, the remaining bisections
//    change nothing.
std::vector<Event> Bounce(double gamma, double omega, double amp, double mass, double phi_to) {
  std::vector<Event> ev;
  const double s_off = 1.0 / gamma;  // take-off when sin φ ≥ 1/Γ
  if (gamma <= 1.0) return ev;       // never leaves: caller handles pure contact
  const double asin_off = std::asin(s_off);
  // First take-off from rest (vibration starts at φ = 0, bed at rest on the plate).
  double phi0 = asin_off;
  const double dth = kMarchStep;
  const double rot_c = std::cos(dth), rot_s = std::sin(dth);
  const double rot16_c = std::cos(kCoarseSteps * dth), rot16_s = std::sin(kCoarseSteps * dth);
  const double coarse_len = kCoarseSteps * dth * (1 + 1e-9);  // the sums' rounding included
  const double clear = (1 + s_off) * coarse_len * coarse_len / 8 * 1.001 + kMarchExactBelow;
  const std::array<double, kCoarseTable>& grid = CoarseGrid();
  while (phi0 < phi_to) {
    const double s0 = std::sin(phi0), c0 = std::cos(phi0);
    auto h = [&](double th) { return s0 + th * c0 - th * th / (2 * gamma) - std::sin(phi0 + th); };
    double a = 0, b = dth;
    long k = 1;  // b is the grid's point b_k
    // h on the march's grid, with sin(φ0 + b) by a rotation recurrence in
    // steps of dth (re-evaluated exactly every kMarchResync steps); near a
    // root, exactly. The signs, so the bracket, are those of the exact h.
    double sb = std::sin(phi0 + b), cb = std::cos(phi0 + b);
    int since_exact = 0;
    auto h_grid = [&] {
      const double fast = s0 + b * c0 - b * b / (2 * gamma) - sb;
      return std::fabs(fast) < kMarchExactBelow ? h(b) : fast;
    };
    auto step = [&] {
      a = b;
      b += dth;
      ++k;
      if (++since_exact == kMarchResync) {
        since_exact = 0;
        sb = std::sin(phi0 + b);
        cb = std::cos(phi0 + b);
      } else {
        const double next = sb * rot_c + cb * rot_s;
        cb = cb * rot_c - sb * rot_s;
        sb = next;
      }
    };
    // Skip the double/triple root at θ = 0: march until h > 0 once, then to the sign change.
    while (h_grid() <= 0 && b < 4 * dth) step();
    int fine_left = 0;  // after a refused coarse step, single steps over its length
    for (;;) {
      const double hb = h_grid();
      if (hb <= 0) break;
      const long j = (k - 1) / kCoarseSteps;
      if (fine_left == 0 && hb > clear && (k - 1) % kCoarseSteps == 0 && j + 1 < kCoarseTable) {
        const double bb = grid[j + 1];
        const bool exact = since_exact + kCoarseSteps >= kMarchResync;
        const double sbb = exact ? std::sin(phi0 + bb) : sb * rot16_c + cb * rot16_s;
        const double cbb = exact ? std::cos(phi0 + bb) : cb * rot16_c - sb * rot16_s;
        if (s0 + bb * c0 - bb * bb / (2 * gamma) - sbb > clear) {
          a = grid[j];
          for (int i = 1; i < kCoarseSteps; ++i) a += dth;  // b_{k+15}
          b = bb;
          k += kCoarseSteps;
          sb = sbb;
          cb = cbb;
          since_exact = exact ? 0 : since_exact + kCoarseSteps;
          continue;
        }
        fine_left = kCoarseSteps;
      }
      if (fine_left > 0) --fine_left;
      step();
      if (b > 1e4) throw std::runtime_error("reduced model: no landing found");
    }
    // The root by Newton's method in the bracket, to decide the bisection's
    // early midpoints without h.
    double r = 0.5 * (a + b), tol = -1.0;
    {
      double hp = 0.0, delta = 1.0;
      for (int it = 0; it < 12 && std::fabs(delta) > 1e-12; ++it) {
        const double sp = std::sin(phi0 + r), cp = std::cos(phi0 + r);
        hp = c0 - r / gamma - cp;
        if (!(hp < 0)) break;
        delta = (s0 + r * c0 - r * r / (2 * gamma) - sp) / hp;
        r = std::clamp(r - delta, a, b);
      }
      // |h''| <= 1 + 1/Γ: h' varies by at most that times the bracket's width.
      const double slope = -hp - (1 + s_off) * (b - a);
      // h's rounding error: the argument of the sine and the sum's terms.
      const double h_err = 0x1p-52 * (std::fabs(phi0) + b + b * b / gamma + 4.0);
      if (slope > 0.05 && std::fabs(delta) <= 1e-12) tol = std::max(1e-10, 100 * h_err / slope + 1e-11);
    }
    for (int it = 0; it < 60; ++it) {
      const double m = 0.5 * (a + b);
      if (m == a || m == b) {
        (h(m) > 0 ? a : b) = m;  // a, b adjacent: the remaining bisections repeat this one
        break;
      }
      const bool above = tol > 0 && std::fabs(m - r) > tol ? m < r : h(m) > 0;
      (above ? a : b) = m;
    }
    const double th = b;
    const double phl = phi0 + th;
    const double v = c0 - th / gamma - std::cos(phl);  // ball minus plate, units A ω (< 0)
    Event e;
    e.phi_takeoff = phi0;
    e.t_land = phl / omega;
    e.impulse = mass * amp * omega * std::fabs(v);
    // Contact after landing?
    double phm = std::fmod(phl, kTwoPi);
    double next_off;
    if (std::sin(phl) >= s_off && phm >= asin_off && phm <= kPi - asin_off) {
      next_off = phl;  // leaves at once
    } else {
      // next φ ≥ phl with φ mod 2π = asin_off
      const double base = phl - phm;
      next_off = base + asin_off;
      if (next_off <= phl) next_off += kTwoPi;
    }
    e.t_off = next_off / omega;
    ev.push_back(e);
    phi0 = next_off;
  }
  return ev;
}

// Adds ∫ f over [a, b) into sample bins of width 1/R starting at t0, using the
// antiderivative F (so bins get exact integrals).
template <class Anti>
void AddSegment(std::vector<double>& bins, double t0, double R, double a, double b, Anti F) {
  const double ua = (a - t0) * R, ub = (b - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long k1 = std::min<long>(static_cast<long>(bins.size()) - 1, static_cast<long>(std::floor(ub)));
  double prev_t = std::max(a, t0 + k0 / R), prev = F(prev_t);  // each boundary evaluated once
  for (long k = k0; k <= k1; ++k) {
    const double hi = std::min(b, t0 + (k + 1) / R);
    if (hi > prev_t) {
      const double v = F(hi);
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
  }
}

// cos x and sin x at the bins' boundaries, x = fl(ω fl(t0 + fl((k + 1)/R)))
// for boundary k (the argument the antiderivatives evaluate), within
// kGridTrigError of std::cos and std::sin: x_s exactly every kGridSync
// boundaries; in between, by the angle-sum formula from x_s and a table of
// cos α_j, sin α_j, α_j = fl(j ω/R), corrected to first order for the rest
// δ = (x − x_s) − α_j (exact by Sterbenz; |δ| ~ 1e-13, from the boundaries'
// and the products' rounding; δ² dropped). Error: the four libm values'
// (< 0.55 ulp each), the products' and the sum's rounding, < 4.5e-16; with
// std::cos's own, < 5.1e-16.
constexpr double kGridTrigError = 8e-16;
class GridTrig {
 public:
  static constexpr long kGridSync = 128;
  GridTrig(double omega, double R) {
    for (long j = 0; j < kGridSync; ++j) {
      alpha_[j] = double(j) * (omega / R);
      cos_[j] = std::cos(alpha_[j]);
      sin_[j] = std::sin(alpha_[j]);
    }
  }
  // cos x, sin x for boundary k with argument x.
  void At(long k, double x, double* c, double* s) {
    if (k < sync_k_ || k >= sync_k_ + kGridSync) {
      sync_k_ = k;
      x_sync_ = x;
      c_sync_ = *c = std::cos(x);
      s_sync_ = *s = std::sin(x);
      return;
    }
    const long j = k - sync_k_;
    const double C = c_sync_ * cos_[j] - s_sync_ * sin_[j];
    const double S = s_sync_ * cos_[j] + c_sync_ * sin_[j];
    const double d = (x - x_sync_) - alpha_[j];
    *c = C - S * d;
    *s = S + C * d;
  }

 private:
  std::array<double, kGridSync> alpha_{}, cos_{}, sin_{};
  long sync_k_ = -1 - kGridSync;
  double x_sync_ = 0, c_sync_ = 1, s_sync_ = 0;
};

// The contact law's antiderivative Fc(t, cos ωt) at boundary k, bit for bit
// Fc(t, std::cos(ωt)): Fc is non-decreasing in the cosine and so is its
// rounded evaluation (Γ, ω, W > 0; each rounded operation is monotonic), so
// where Fc at the ends of GridTrig's bracket [c − e, c + e] agrees, that is
// its value at std::cos's result, which lies inside; elsewhere (~1 % of the
// boundaries) std::cos itself.
template <class FC>
double ContactAt(GridTrig& trig, long k, double t, double omega, FC Fc) {
  const double x = omega * t;
  double c, s;
  trig.At(k, x, &c, &s);
  const double lo = Fc(t, c - kGridTrigError), hi = Fc(t, c + kGridTrigError);
  return lo == hi ? lo : Fc(t, std::cos(x));
}

// AddSegment(bins, t0, R, a, b, Fc) and then AddSegment(bins, t0, R, a, e,
// Fd), e <= b, in one pass: every bin receives the same increments in the
// same order (Fc's, then Fd's). Fc(t, c) and Fd(t, c, s) take c = cos ωt and
// s = sin ωt, evaluated once where both are needed at the same t; where
// Fd_monotone(t), Fd(t, c, s) is monotonic in the same sense in c and in s,
// and both values come from GridTrig's bracket (as in ContactAt) when it
// decides them.
template <class FC, class FD, class FM>
void AddSegmentPair(std::vector<double>& bins, double t0, double R, double a, double b, double e, double omega,
                    GridTrig& trig, FC Fc, FD Fd, FM Fd_monotone) {
  const double ua = (a - t0) * R, ub = (b - t0) * R, ue = (e - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long last = static_cast<long>(bins.size()) - 1;
  const long k1 = std::min<long>(last, static_cast<long>(std::floor(ub)));
  const long k1e = std::min<long>(last, static_cast<long>(std::floor(ue)));
  double prev_t = std::max(a, t0 + k0 / R), prev_te = prev_t;
  double prev, prev_e;
  {
    const double x = omega * prev_t;
    const double c = std::cos(x), s = std::sin(x);
    prev = Fc(prev_t, c);
    prev_e = Fd(prev_t, c, s);
  }
  for (long k = k0; k <= std::max(k1, k1e); ++k) {
    const double grid = t0 + (k + 1) / R;
    const double hi = std::min(b, grid), hi_e = std::min(e, grid);
    const bool with_c = k <= k1 && hi > prev_t, with_d = k <= k1e && hi_e > prev_te;
    if (with_c && with_d && hi == hi_e) {
      const double x = omega * hi;
      double v, ve;
      // Both from GridTrig's bracket where it decides them (Fc and, where
      // Fd_monotone(t), Fd are monotonic in each of c and s: see ContactAt).
      double c, s;
      bool decided = false;
      if (hi == grid && Fd_monotone(hi)) {
        trig.At(k, x, &c, &s);
        const double eps = kGridTrigError;
        const double lo = Fc(hi, c - eps), up = Fc(hi, c + eps);
        const double lo_e = Fd(hi, c - eps, s - eps), up_e = Fd(hi, c + eps, s + eps);
        decided = lo == up && lo_e == up_e;
        v = lo;
        ve = lo_e;
      }
      if (!decided) {
        c = std::cos(x);
        s = std::sin(x);
        v = Fc(hi, c);
        ve = Fd(hi, c, s);
      }
      bins[k] += v - prev;
      bins[k] += ve - prev_e;
      prev = v;
      prev_t = hi;
      prev_e = ve;
      prev_te = hi;
      continue;
    }
    if (with_c) {
      const double v = hi == grid ? ContactAt(trig, k, hi, omega, Fc) : Fc(hi, std::cos(omega * hi));
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
    if (with_d) {
      const double x = omega * hi_e;
      const double ve = Fd(hi_e, std::cos(x), std::sin(x));
      bins[k] += ve - prev_e;
      prev_e = ve;
      prev_te = hi_e;
    }
  }
}

// The late hump's bins (AddSegment of jh (1 − cos πu)/2, u = (t − h0)/τ
// clamped to [0, 1], over [h0, h0 + τ)) with cos πu at the bins' boundaries
// t0 + (k + 1)/R by a rotation recurrence in steps of π/(Rτ), re-evaluated
// exactly every kHumpResync boundaries and at the segment's ends. The
// recurrence follows the ideal angle; the boundaries' own rounding moves
// the argument AddSegment evaluates, fl(π fl((t − h0)/τ)), by up to ~1e-13
// from it (τ down to 0.2 ms), so each value is corrected to first order to
// that argument: cos(x + δ) = cos x − δ sin x (δ² ~ 1e-26 dropped). Left:
// the recurrence's rounding (< 1e-14 over kHumpResync steps).
constexpr long kHumpResync = 64;

// AddSegment of the contact law W (t + Γ cos(ωt)/ω), its values at the
// bins' boundaries by ContactAt (the same values).
template <class FC>
void AddContactSegment(std::vector<double>& bins, double t0, double R, double a, double b, double omega, GridTrig& trig,
                       FC Fc) {
  const double ua = (a - t0) * R, ub = (b - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long k1 = std::min<long>(static_cast<long>(bins.size()) - 1, static_cast<long>(std::floor(ub)));
  double prev_t = std::max(a, t0 + k0 / R), prev = Fc(prev_t, std::cos(omega * prev_t));
  for (long k = k0; k <= k1; ++k) {
    const double grid = t0 + (k + 1) / R;
    const double hi = std::min(b, grid);
    if (hi > prev_t) {
      const double v = hi == grid ? ContactAt(trig, k, hi, omega, Fc) : Fc(hi, std::cos(omega * hi));
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
  }
}
void AddHump(std::vector<double>& bins, double t0, double R, double h0, double tau, double jh) {
  auto u_of = [&](double t) { return std::clamp((t - h0) / tau, 0.0, 1.0); };
  auto F = [&](double cos_pi_u) { return jh * 0.5 * (1 - cos_pi_u); };
  const double a = h0, b = h0 + tau;
  const double ua = (a - t0) * R, ub = (b - t0) * R;
  long k0 = std::max<long>(0, static_cast<long>(std::floor(ua)));
  const long k1 = std::min<long>(static_cast<long>(bins.size()) - 1, static_cast<long>(std::floor(ub)));
  double prev_t = std::max(a, t0 + k0 / R), prev = F(std::cos(kPi * u_of(prev_t)));
  const double step = kPi / (R * tau), rot_c = std::cos(step), rot_s = std::sin(step);
  double c = 0.0, s = 0.0, x_sync = 0.0;  // the recurrence's cos, sin; the argument at its last exact evaluation
  long since = kHumpResync;
  for (long k = k0; k <= k1; ++k) {
    const double grid = t0 + (k + 1) / R;
    const double hi = std::min(b, grid);
    const double u = (grid - h0) / tau;
    const double x = kPi * u_of(grid);  // AddSegment's argument at this boundary
    double cos_x;
    if (since == kHumpResync || !(u > 0.0 && u < 1.0)) {
      c = cos_x = std::cos(x);
      s = std::sin(x);
      x_sync = x;
      since = u > 0.0 && u < 1.0 ? 0 : kHumpResync;
    } else {
      const double next = c * rot_c - s * rot_s;
      s = s * rot_c + c * rot_s;
      c = next;
      cos_x = c - s * (x - (x_sync + double(since) * step));
    }
    ++since;
    if (hi > prev_t) {
      const double v = F(hi == grid ? cos_x : std::cos(kPi * u_of(hi)));
      bins[k] += v - prev;
      prev = v;
      prev_t = hi;
    }
  }
}

}  // namespace

double Gamma(double freq_hz, double amp_m) {
  const double w = kTwoPi * freq_hz;
  return amp_m * w * w / kGravity;
}

namespace {
// Bracketing node index i and weight u in [0, 1] of x on increasing nodes
// (x = (1 − u) n[i] + u n[i+1]); constant beyond the ends.
void Bracket(const std::vector<double>& n, double x, size_t* i, double* u) {
  if (n.size() < 2 || x <= n.front()) {
    *i = 0;
    *u = 0;
    return;
  }
  if (x >= n.back()) {
    *i = n.size() - 2;
    *u = 1;
    return;
  }
  size_t k = 0;
  while (k + 2 < n.size() && x > n[k + 1]) ++k;
  *i = k;
  *u = (x - n[k]) / (n[k + 1] - n[k]);
}

// The bilinear interpolation of a [gamma node][kappa node] table at (Γ, κ),
// constant beyond the outer nodes. κ on a logarithmic scale: the bed's
// behaviour changes fastest for thin beds (0.2 g/cm² is under two layers of
// seeds), and κ enters the physics as a ratio of thicknesses.
struct NodeWeights {
  size_t gi = 0, gj = 0, ki = 0, kj = 0;
  double gu = 0, ku = 0;
  double At(const std::vector<std::vector<double>>& t) const {
    return (1 - gu) * ((1 - ku) * t[gi][ki] + ku * t[gi][kj]) + gu * ((1 - ku) * t[gj][ki] + ku * t[gj][kj]);
  }
};
NodeWeights WeightsAt(const std::vector<double>& gamma_nodes, const std::vector<double>& kappa_nodes, double gamma,
                      double kappa) {
  if (gamma_nodes.empty() || kappa_nodes.empty()) throw std::runtime_error("reduced model: empty parameter table");
  NodeWeights w;
  Bracket(gamma_nodes, gamma, &w.gi, &w.gu);
  std::vector<double> ln_nodes(kappa_nodes.size());
  for (size_t k = 0; k < ln_nodes.size(); ++k) ln_nodes[k] = std::log(kappa_nodes[k]);
  Bracket(ln_nodes, std::log(std::max(kappa, 1e-6)), &w.ki, &w.ku);
  w.gj = std::min(w.gi + 1, gamma_nodes.size() - 1);
  w.kj = std::min(w.ki + 1, kappa_nodes.size() - 1);
  return w;
}
}  // namespace

double ReducedParams::UnvalidatedWeight(int seed_type, double gamma, double kappa) const {
  const int s = seed_type == 2 ? 1 : 0;
  if (unvalidated[s].empty()) return 0;
  return WeightsAt(gamma_nodes, kappa_nodes, gamma, kappa).At(unvalidated[s]);
}

ReducedShape ReducedParams::Shape(int seed_type, double gamma, double kappa) const {
  const int s = seed_type == 2 ? 1 : 0;
  ReducedShape r;
  const NodeWeights nw = WeightsAt(gamma_nodes, kappa_nodes, gamma, kappa);
  auto at = [&](const std::vector<std::vector<double>>& t) { return nw.At(t); };
  r.delay_s = std::clamp(at(delay_s[s]), -15e-3, 20e-3);
  r.width_s = std::clamp(at(width_s[s]), 0.1e-3, 30e-3);
  r.dip = std::clamp(at(dip[s]), 0.0, 0.95);
  r.recover_s = std::clamp(at(recover_s[s]), 0.2e-3, 30e-3);
  r.scatter = width_scatter[s].empty() ? 0.0 : std::max(0.0, at(width_scatter[s]));
  r.momentum_sd = momentum_sd[s].empty() ? 0.0 : std::max(0.0, at(momentum_sd[s]));
  r.landing_jitter_s = landing_jitter_s[s].empty() ? 0.0 : std::clamp(at(landing_jitter_s[s]), 0.0, 30e-3);
  // Between the flight onset (Γ = 1) and the lowest node, taper every shape
  // parameter linearly to the rigid bed's (no delay, the narrowest pulse, no
  // dip, no stored momentum, no scatter): as Γ → 1⁺ the flight and its
  // landing vanish, so the dilated-bed corrections must too. Holding the
  // lowest node's values instead (version 4) switched a full post-impact dip
  // on at Γ = 1⁺, and readings at 9 Hz / 3.1–3.2 mm (Γ 1.01–1.04) fell up to
  // 4.6 mV below the full DEM's.
  if (gamma < gamma_nodes.front() && gamma_nodes.front() > 1.0) {
    const double u = std::clamp((gamma - 1.0) / (gamma_nodes.front() - 1.0), 0.0, 1.0);
    r.delay_s *= u;
    r.width_s = 0.1e-3 + u * (r.width_s - 0.1e-3);
    r.dip *= u;
    r.scatter *= u;
    r.momentum_sd *= u;
    r.landing_jitter_s *= u;
  }
  return r;
}

ForceWaveform RunReducedShape(const ForceRequest& req, const ReducedShape& shape) {
  const auto wall0 = std::chrono::steady_clock::now();
  if (req.seed_type != 1 && req.seed_type != 2) throw std::invalid_argument("seed type must be 1 or 2");
  if (!(req.freq_hz > 0 && req.amp_m >= 0 && req.sma_g_cm2 > 0 && req.duration_s > 0))
    throw std::invalid_argument("reduced model: f, A, SMA and duration must be positive");
  if (!(req.sample_hz >= 1e3 && req.sample_hz <= 1e6)) throw std::invalid_argument("sample rate out of range");
  ForceWaveform out;
  out.model = "reduced";
  const int n = SeedCount(req.seed_type, req.sma_g_cm2, req.patch_m);
  const double M = n * SeedType(req.seed_type).Mass();
  const double W = M * kGravity;
  const double omega = kTwoPi * req.freq_hz, A = req.amp_m;
  const double gamma = Gamma(req.freq_hz, A);
  const double T = 1.0 / req.freq_hz;
  const double R = req.sample_hz;
  // Written window: starts after kTransientCycles cycles of the model, with
  // req.window_in_flight half a cycle after the centre of the last landing
  // pulse before it (in the flight phase), so no pulse straddles the
  // window's ends and each of its whole cycles holds one whole landing.
  const int whole = static_cast<int>(std::floor(req.duration_s * req.freq_hz + 1e-9));
  const long nsamp = static_cast<long>(std::ceil(req.duration_s * R - 1e-9));  // rounded up to whole samples
  // The bed's landings, computed once for both uses below: Bounce's events
  // up to a phase are those up to any larger one that took off before it.
  std::vector<Event> landings;
  const double t_first = kTransientCycles * T;
  const double phi_pre = omega * (t_first + 2 * T + std::fabs(shape.delay_s));
  if (gamma > 1.0) {
    const double t_end_max = (kTransientCycles + 2) * T + nsamp / R;  // start_phase < 1, and a cycle to spare
    landings = Bounce(gamma, omega, A, M, std::max(phi_pre, omega * (t_end_max + 2 * T + shape.delay_s)));
  }
  auto took_off_before = [&](double phi_to) {
    std::vector<Event> ev;
    for (const Event& e : landings)
      if (e.phi_takeoff < phi_to) ev.push_back(e);
    return ev;
  };
  double start_phase = 0.0;
  if (req.window_in_flight && gamma > 1.0) {
    double centre = -1.0;
    for (const Event& e : took_off_before(phi_pre)) {
      const double c = e.t_land + shape.delay_s + 0.5 * shape.width_s;
      if (c < t_first) centre = c;
    }
    if (centre >= 0.0) {
      start_phase = centre / T + 0.5;
      start_phase -= std::floor(start_phase);
    }
  }
  const double t0 = (kTransientCycles + start_phase) * T;
  const double t_end = t0 + nsamp / R;
  const double t_whole = t0 + std::max(whole, 0) * T;
  // The bins: each sample's impulse (the contact phases, then the landing
  // pulses), turned into the interval-averaged force at the end.
  out.force_n.assign(nsamp, 0.0);
  std::vector<double>& contact = out.force_n;
  std::vector<double>& pulses = out.force_n;
  auto contact_anti = [&](double t) { return W * (t + gamma * std::cos(omega * t) / omega); };
  auto contact_anti_c = [&](double t, double cos_wt) { return W * (t + gamma * cos_wt / omega); };
  GridTrig trig(omega, R);
  double C = 0, P = 0;  // over the whole-cycle window
  const double delay = shape.delay_s, width = shape.width_s;
  std::vector<double> pulse_t, pulse_w, pulse_j;
  if (gamma <= 1.0) {
    AddContactSegment(contact, t0, R, t0, t_end, omega, trig, contact_anti_c);
    C = contact_anti(t_whole) - contact_anti(t0);
  } else {
    const std::vector<Event> ev = took_off_before(omega * (t_end + 2 * T + delay));
    Rng rng(req.seed ^ 0x5EEDF0CEull);
    Rng jrng(req.seed ^ 0x1A7D1E77ull);  // landing jitter: its own stream, so the width draws stay the same
    const bool jitter = req.stored_momentum && shape.landing_jitter_s > 0;
    for (size_t k = 0; k < ev.size(); ++k) {
      const Event& e = ev[k];
      double xi = rng.Normal();
      xi = std::clamp(xi, -2.5, 2.5);
      const double wk = req.width_scatter ? width * std::max(0.3, 1 + shape.scatter * xi) : width;
      const double tl = e.t_land + delay;
      // The landing pulse (not the contact phase) shifted by the jitter.
      const double tp = jitter ? tl + shape.landing_jitter_s * std::clamp(jrng.Normal(), -2.5, 2.5) : tl;
      if (e.t_off > tl) {
        const double d = shape.dip, tau = shape.recover_s;
        const double de = std::min(e.t_off, tl + tau);
        // The dip's antiderivative, with cos ωt and sin ωt given.
        auto dip_anti_cs = [&](double t, double cos_wt, double sin_wt) {
          const double sd = t - tl;
          return W * d * ((t - sd * sd / (2 * tau)) +
                          gamma * ((1 - sd / tau) * cos_wt / omega + sin_wt / (omega * omega * tau)));
        };
        if (d > 0)
          AddSegmentPair(contact, t0, R, tl, e.t_off, de, omega, trig, contact_anti_c,
                         [&](double t, double c, double s) { return -dip_anti_cs(t, c, s); },
                         // W d > 0 and Γ/(ω² τ) > 0: non-decreasing in s, and in c where 1 − (t − tl)/τ >= 0
                         [&](double t) { return 1 - (t - tl) / tau >= 0.0; });
        else
          AddContactSegment(contact, t0, R, tl, e.t_off, omega, trig, contact_anti_c);
        const double a = std::max(tl, t0), b = std::min(e.t_off, t_whole);
        if (b > a) C += contact_anti(b) - contact_anti(a);
        // Post-impact dip: the in-contact force is reduced by
        // d (1 − (t − tl)/τ) W (1 − Γ sin ωt) over [tl, tl + τ]; kHumpShare of
        // that momentum arrives later as a half-sine hump over [tl + τ/2, tl + 3τ/2]
        // (the upper, dilated part of the bed landing after the bottom), the
        // rest with the landing impulse.
        if (d > 0) {
          auto dip_anti = [&](double t) { return dip_anti_cs(t, std::cos(omega * t), std::sin(omega * t)); };
          // (its bins were added with the contact phase's, above)
          const double da = std::max(tl, t0), db = std::min(de, t_whole);
          if (db > da) C -= dip_anti(db) - dip_anti(da);
          const double jh = kHumpShare * (dip_anti(de) - dip_anti(tl));
          const double h0 = tl + 0.5 * tau;
          auto hump_anti = [&](double t) {
            const double u = std::clamp((t - h0) / tau, 0.0, 1.0);
            return jh * 0.5 * (1 - std::cos(kPi * u));
          };
          AddHump(contact, t0, R, h0, tau, jh);
          C += hump_anti(t_whole) - hump_anti(t0);
        }
      }
      pulse_t.push_back(tp);
      pulse_w.push_back(wk);
      pulse_j.push_back(e.impulse);
      // Share of this pulse inside the whole-cycle window.
      auto cdf = [&](double t) {
        const double u = std::clamp((t - tp) / wk, 0.0, 1.0);
        return 0.5 * (1 - std::cos(kPi * u));
      };
      P += e.impulse * (cdf(t_whole) - cdf(t0));
    }
  }
  double factor = 1;
  if (whole > 0 && P > 0) factor = (W * (t_whole - t0) - C) / P;
  // Stored momentum (optional): landing k delivers J_k + q_{k−1} − q_k, with
  // q_k the momentum the bed carries past landing k, independent normal draws
  // of standard deviation momentum_sd × W T from their own stream of the
  // request's seed, each bounded by 45 % of the smaller neighbouring impulse
  // (so every impulse stays positive). The q terms telescope: a window's
  // impulse differs from W × its length by the q at its two ends only, so the
  // mean over n cycles scatters as 1/n, as the bed's stored momentum makes it.
  std::vector<double> pulse_q(pulse_j.size() + 1, 0.0);  // q before landing k: pulse_q[k]
  if ((req.stored_momentum || req.momentum_transfer) && shape.momentum_sd > 0 && pulse_j.size() > 1) {
    Rng qrng(req.seed ^ 0x5107EDB0ull);
    for (size_t k = 0; k + 1 < pulse_j.size(); ++k) {
      const double bound = 0.45 * factor * std::min(pulse_j[k], pulse_j[k + 1]);
      pulse_q[k + 1] = std::clamp(shape.momentum_sd * W * T * qrng.Normal(), -bound, bound);
    }
  }
  double Pq = 0;  // change of the whole-cycle window's impulse from the q terms
  for (size_t k = 0; k < pulse_t.size(); ++k) {
    const double dq = pulse_q[k] - pulse_q[k + 1];
    if (dq == 0) continue;
    const double tl = pulse_t[k], wk = pulse_w[k];
    auto cdf = [&](double t) {
      const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
      return 0.5 * (1 - std::cos(kPi * u));
    };
    Pq += dq * (cdf(t_whole) - cdf(t0));
  }
  out.range_note.clear();
  for (size_t k = 0; k < pulse_t.size(); ++k) {
    const double tl = pulse_t[k], wk = pulse_w[k], J = pulse_j[k] * factor + pulse_q[k] - pulse_q[k + 1];
    if (tl + wk < t0 || tl > t_end) continue;
    AddSegment(pulses, t0, R, tl, tl + wk, [&](double t) {
      const double u = std::clamp((t - tl) / wk, 0.0, 1.0);
      return J * 0.5 * (1 - std::cos(kPi * u));
    });
  }
  out.sample_hz = R;
  out.t_s.resize(nsamp);
  out.floor_z_m.resize(nsamp);
  {
    // Two loops on unaliased pointers, so that both are vectorised.
    double* __restrict const force = out.force_n.data();
    double* __restrict const t_s = out.t_s.data();
    for (long k = 0; k < nsamp; ++k) force[k] *= R;
    // Time from the tray's phase 0 of the first written cycle (so z = A sin ωt).
    const double t_start = start_phase * T;
    for (long k = 0; k < nsamp; ++k) t_s[k] = t_start + (k + 0.5) / R;
  }
  // Tray position by a rotation recurrence, re-synchronised every 1024
  // samples. The blocks of 1024 are independent: four of them run side by
  // side (the recurrence's latency, not its arithmetic, set the time), each
  // the same sequence as alone.
  const double cs = std::cos(omega / R), sn = std::sin(omega / R);
  constexpr long kBlock = 1024, kSide = 4;
  for (long base = 0; base < nsamp; base += kSide * kBlock) {
    double zs[kSide], zc[kSide];
    for (long q = 0; q < kSide; ++q) {
      const long k = std::min(base + q * kBlock, nsamp - 1);
      zs[q] = std::sin(omega * (out.t_s[k] + kTransientCycles * T));
      zc[q] = std::cos(omega * (out.t_s[k] + kTransientCycles * T));
    }
    const long len = std::min(kBlock, nsamp - base);  // the first block's length, the longest
    for (long j = 0; j < len; ++j) {
      for (long q = 0; q < kSide; ++q) {
        if (j > 0) {
          const double ns = zs[q] * cs + zc[q] * sn;
          zc[q] = zc[q] * cs - zs[q] * sn;
          zs[q] = ns;
        }
        const long k = base + q * kBlock + j;
        if (k < nsamp) out.floor_z_m[k] = A * zs[q];
      }
    }
  }
  out.seed_count = n;
  out.seed_mass_kg = M;
  out.patch_area_m2 = req.patch_m * req.patch_m;
  out.weight_n = W;
  out.whole_cycles = whole;
  // Whole cycles: exact by construction. Shorter window: its own mean.
  if (whole > 0) {
    out.mean_force_n = (C + P * factor + Pq) / (t_whole - t0);
  } else {
    double s = 0;
    for (long k = 0; k < nsamp; ++k) s += out.force_n[k];
    out.mean_force_n = nsamp > 0 ? s / nsamp : W;
  }
  out.balance_factor = factor;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return out;
}

ForceWaveform RunReducedModel(const ForceRequest& req, const ReducedParams& p) {
  const double gamma = Gamma(req.freq_hz, req.amp_m);
  const ReducedShape s = p.Shape(req.seed_type, gamma, req.sma_g_cm2);
  ForceWaveform w = RunReducedShape(req, s);
  std::ostringstream note;
  auto out_of = [&](const char* what, double v, double lo, double hi, const char* unit) {
    if (v < lo - 1e-12 || v > hi + 1e-12)
      note << (note.tellp() > 0 ? "; " : "") << what << " = " << v << (*unit ? " " : "") << unit
           << " outside the validated range [" << lo << ", " << hi << "]";
  };
  out_of("f", req.freq_hz, p.f_min, p.f_max, "Hz");
  out_of("A", req.amp_m * 1e3, p.a_min_m * 1e3, p.a_max_m * 1e3, "mm");
  out_of("SMA", req.sma_g_cm2, p.k_min, p.k_max, "g/cm^2");
  out_of("Gamma", gamma, 0.0, p.gamma_max, "");
  const double unvalidated = p.UnvalidatedWeight(req.seed_type, gamma, req.sma_g_cm2);
  if (unvalidated > kUnvalidatedWeightFlag)
    note << (note.tellp() > 0 ? "; " : "") << "thick bed at high Gamma (weight " << unvalidated
         << " of nodes where the expected force is not validated, above " << kUnvalidatedWeightFlag
         << "): the parameter file marks the expected force there as not matching the full DEM (models/reduced/README.md)";
  w.range_note = note.str();
  w.in_validated_range = w.range_note.empty();
  return w;
}

std::string DefaultReducedParamsPath() { return circuit::DataPath("models/reduced/params.json"); }

namespace {
constexpr int kTables = 7;
constexpr const char* kTableKeys[kTables] = {"delay_ms", "width_ms", "dip", "recover_ms", "momentum_sd_rel",
                                             "width_scatter_rel", "landing_jitter_ms"};
constexpr double kTableScale[kTables] = {1e-3, 1e-3, 1, 1e-3, 1, 1, 1e-3};  // file unit → SI
std::vector<std::vector<double>>* Table(ReducedParams& p, int s, int key) {
  switch (key) {
    case 0: return &p.delay_s[s];
    case 1: return &p.width_s[s];
    case 2: return &p.dip[s];
    case 3: return &p.recover_s[s];
    case 4: return &p.momentum_sd[s];
    case 5: return &p.width_scatter[s];
    default: return &p.landing_jitter_s[s];
  }
}
}  // namespace

ReducedParams LoadReducedParams(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read reduced-model parameters " + path);
  nlohmann::json j;
  try {
    in >> j;
    ReducedParams p;
    p.model_version = j.at("model_version").get<int>();
    // Version 6 (seedsim_dem_fit --scatter-cycles flight, a trial) has
    // version 5's format.
    if (p.model_version != 5 && p.model_version != 6)
      throw std::runtime_error("model_version " + std::to_string(p.model_version) + " (5 or 6 expected)");
    const auto& r = j.at("validated_range");
    p.f_min = r.at("f_hz")[0];
    p.f_max = r.at("f_hz")[1];
    p.a_min_m = r.at("amp_mm")[0].get<double>() * 1e-3;
    p.a_max_m = r.at("amp_mm")[1].get<double>() * 1e-3;
    p.k_min = r.at("sma_g_cm2")[0];
    p.k_max = r.at("sma_g_cm2")[1];
    p.gamma_max = r.at("gamma_max");
    p.gamma_nodes = j.at("gamma_nodes").get<std::vector<double>>();
    p.kappa_nodes = j.at("kappa_nodes").get<std::vector<double>>();
    auto increasing = [](const std::vector<double>& v) {
      if (v.empty()) return false;
      for (size_t i = 1; i < v.size(); ++i)
        if (!(v[i] > v[i - 1])) return false;
      return true;
    };
    if (!increasing(p.gamma_nodes) || !increasing(p.kappa_nodes))
      throw std::runtime_error("gamma_nodes and kappa_nodes must be non-empty and increasing");
    for (int s = 0; s < 2; ++s) {
      const auto& e = j.at("seed_types").at(std::to_string(s + 1));
      for (int key = 0; key < kTables; ++key) {
        auto& t = *Table(p, s, key);
        t = e.at(kTableKeys[key]).get<std::vector<std::vector<double>>>();
        if (t.size() != p.gamma_nodes.size()) throw std::runtime_error(std::string(kTableKeys[key]) + ": one row per gamma node expected");
        for (auto& row : t) {
          if (row.size() != p.kappa_nodes.size())
            throw std::runtime_error(std::string(kTableKeys[key]) + ": one value per kappa node expected");
          for (double& v : row) {
            if (!std::isfinite(v)) throw std::runtime_error(std::string(kTableKeys[key]) + ": not a finite number");
            v *= kTableScale[key];
          }
        }
      }
    }
    // Optional (absent in tables written before it): 1 at a node where the
    // expected force is known not to hold, 0 elsewhere.
    for (int s = 0; s < 2; ++s) {
      const auto& e = j.at("seed_types").at(std::to_string(s + 1));
      if (!e.contains("unvalidated_node")) continue;
      p.unvalidated[s] = e.at("unvalidated_node").get<std::vector<std::vector<double>>>();
      if (p.unvalidated[s].size() != p.gamma_nodes.size()) throw std::runtime_error("unvalidated_node: one row per gamma node expected");
      for (const auto& row : p.unvalidated[s]) {
        if (row.size() != p.kappa_nodes.size()) throw std::runtime_error("unvalidated_node: one value per kappa node expected");
        for (double v : row)
          if (v != 0 && v != 1) throw std::runtime_error("unvalidated_node: 0 or 1 expected");
      }
    }
    p.source = path;
    return p;
  } catch (const std::exception& e) {
    throw std::runtime_error("bad reduced-model parameter file " + path + ": " + e.what());
  }
}

void SaveReducedParams(const ReducedParams& p, const std::string& path) {
  nlohmann::ordered_json j;
  j["model_version"] = p.model_version;
  j["interpolation"] =
      "bilinear in (Gamma, kappa) between the nodes, constant beyond; Gamma = A(2 pi f)^2/g, kappa in g/cm^2; "
      "tables are [gamma node][kappa node]";
  j["validated_range"] = {{"f_hz", {p.f_min, p.f_max}},
                          {"amp_mm", {p.a_min_m * 1e3, p.a_max_m * 1e3}},
                          {"sma_g_cm2", {p.k_min, p.k_max}},
                          {"gamma_max", p.gamma_max}};
  j["gamma_nodes"] = p.gamma_nodes;
  j["kappa_nodes"] = p.kappa_nodes;
  for (int s = 0; s < 2; ++s) {
    nlohmann::ordered_json e;
    for (int key = 0; key < kTables; ++key) {
      std::vector<std::vector<double>> t = *Table(const_cast<ReducedParams&>(p), s, key);
      for (auto& row : t)
        for (double& v : row) v /= kTableScale[key];
      e[kTableKeys[key]] = t;
    }
    if (!p.unvalidated[s].empty()) e["unvalidated_node"] = p.unvalidated[s];
    j["seed_types"][std::to_string(s + 1)] = e;
  }
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << j.dump(2) << "\n";
}

ForceFeatures Features(const ForceWaveform& w, double f, int first_cycle) {
  ForceFeatures F;
  const int total = static_cast<int>(std::floor(w.force_n.size() / w.sample_hz * f + 1e-9));
  if (total - first_cycle < 1) throw std::invalid_argument("Features: not enough whole cycles");
  for (int k = 0; k <= 3; ++k) {
    const std::complex<double> c = Harmonic(w, f, k, first_cycle, total - first_cycle);
    F.h[k] = std::abs(c) / w.weight_n;
    F.phase[k] = std::arg(c);
  }
  // 2nd-order Butterworth 40 Hz low-pass; mean of the per-cycle maxima.
  const double R = w.sample_hz, K = std::tan(kPi * 40.0 / R), q = std::sqrt(2.0);
  const double nrm = 1.0 / (1 + q * K + K * K);
  const double b0 = K * K * nrm, a1 = 2 * (K * K - 1) * nrm, a2 = (1 - q * K + K * K) * nrm;
  double x1, x2, y1, y2;
  x1 = x2 = y1 = y2 = F.h[0] * w.weight_n;
  std::vector<double> cyc_max(total, -1e300);
  for (size_t n = 0; n < w.force_n.size(); ++n) {
    const double x = w.force_n[n];
    const double y = b0 * (x + 2 * x1 + x2) - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    const int c = static_cast<int>(std::floor((n + 0.5) / R * f));
    if (c < total) cyc_max[c] = std::max(cyc_max[c], y);
  }
  const int n = total - first_cycle;
  double s = 0, ss = 0;
  for (int c = first_cycle; c < total; ++c) s += cyc_max[c];
  const double mean = s / n;
  for (int c = first_cycle; c < total; ++c) ss += (cyc_max[c] - mean) * (cyc_max[c] - mean);
  F.lp_peak = mean / w.weight_n;
  F.lp_peak_cv = n > 1 && mean > 0 ? std::sqrt(ss / (n - 1)) / mean : 0.0;
  return F;
}

}  // namespace seedsim::dem
