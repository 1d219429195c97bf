// seedsim::dem — material data (Table 1 of the seed paper) and the derived
// Hertz–Mindlin pair constants. All quantities in SI units.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

namespace seedsim::dem {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.81;  // m/s^2, standard value used in all Γ figures

struct Material {
  double young_pa;   // E
  double poisson;    // ν
  double density;    // ρ, kg/m^3
  double ShearModulus() const { return young_pa / (2.0 * (1.0 + poisson)); }
};

inline Material SeedMaterial() { return {375e6, 0.25, 1080.0}; }
inline Material TrayMaterial() { return {72e9, 0.33, 2800.0}; }

// β from the restitution coefficient e: β = ln e / sqrt(ln² e + π²) (β < 0).
// e = 1 gives β = 0 (no damping).
inline double BetaFromRestitution(double e) {
  if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  const double l = std::log(e);
  return l / std::sqrt(l * l + kPi * kPi);
}

// Constants of one kind of contact (seed–seed or seed–tray).
struct PairLaw {
  double e_star = 0;       // effective Young's modulus E*
  double g_star = 0;       // effective shear modulus G*
  double friction = 0;     // Coulomb μ
  double restitution = 1;  // input e
  double beta = 0;         // from e
  double rolling = 0;      // rolling-resistance coefficient μ_r (0: off)
};

inline PairLaw MakePairLaw(const Material& a, const Material& b, double friction,
                           double restitution, double rolling = 0.0) {
  PairLaw p;
  p.e_star = 1.0 / ((1 - a.poisson * a.poisson) / a.young_pa +
                    (1 - b.poisson * b.poisson) / b.young_pa);
  p.g_star = 1.0 / (2 * (2 - a.poisson) * (1 + a.poisson) / a.young_pa +
                    2 * (2 - b.poisson) * (1 + b.poisson) / b.young_pa);
  p.friction = friction;
  p.restitution = restitution;
  p.beta = BetaFromRestitution(restitution);
  p.rolling = rolling;
  return p;
}

// Table 1 defaults.
inline PairLaw SeedSeedLaw() { return MakePairLaw(SeedMaterial(), SeedMaterial(), 0.48, 0.42); }
inline PairLaw SeedTrayLaw() { return MakePairLaw(SeedMaterial(), TrayMaterial(), 0.32, 0.48); }

// Rayleigh time T_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766) for a sphere of radius R.
inline double RayleighTime(double radius, const Material& m) {
  return kPi * radius * std::sqrt(m.density / m.ShearModulus()) / (0.1631 * m.poisson + 0.8766);
}

}  // namespace seedsim::dem
