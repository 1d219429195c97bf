// seedsim::dem — reduced-order force model: the completely inelastic bouncing
// bed (the completely inelastic bouncing-bed model, models/reduced/README.md) with a fitted impact delay and impact spreading.
//
// The bed of mass M (N seeds, same N as the full DEM for the same patch) is a
// point mass on the plate z = A sin ωt:
//   * in contact: F = M g (1 − Γ sin ωt); take-off when sin ωt ≥ 1/Γ;
//   * in flight: ballistic; it lands at the first root of the height above the
//     plate, with the relative speed v, delivering the impulse J = M v;
//     if the plate then still accelerates downwards faster than g, it leaves
//     again at once.
// The motion is run for kTransientCycles cycles from rest first, so the output
// is on the model's attractor (period 1, period 2 above Γ ≈ 3.3, ...).
// Fitted to the full DEM (models/reduced/params.json, see its README):
//   * delay Δ: each landing (impulse and the start of the contact phase) occurs
//     Δ later than in the point-mass model (a real bed dilates, layers arrive in
//     turn);
//   * width w: the impulse is spread by a unit-area half-sine pulse of width w
//     starting at the delayed landing;
//   * dip d and recovery time τ (two-stage arrival): after landing the contact
//     force is M g (1 − Γ sin ωt)(1 − d (1 − (t − t_L)/τ)) over [t_L, t_L + τ],
//     and 35 % of the momentum this withholds arrives as a half-sine hump over
//     [t_L + τ/2, t_L + 3τ/2] — the bottom of the dilated bed lands first and
//     the upper layers follow (the DEM's post-impact dip and second hump);
//     the other 65 % joins the landing impulse;
//   * scatter σ: cycle-to-cycle relative scatter of the pulse width (so of the
//     peak), drawn from the request's seed; the pulse area is not scattered.
// Momentum balance is exact by construction: the impulses are rescaled by one
// common factor so that the impulse over the whole cycles of the written
// window equals M g × that time (the factor is ≈ 1 on the attractor and is
// reported).
#pragma once

#include <string>

#include "force_model.h"

namespace seedsim::dem {

struct ReducedShape {
  double delay_s = 0;
  double width_s = 0.5e-3;
  double dip = 0;           // contact force right after landing is (1 − dip) × the in-contact law
  double recover_s = 1e-3;  // ... recovering linearly over recover_s; the missing momentum arrives as a hump
  double scatter = 0;
};

// Fitted parameters: for each seed type, delay, width, dip and recovery time
// as functions of Γ and κ: p = c0 + c1 (Γ − 2) + c2 (κ − 1) + c3 (Γ − 2)² + c4 (Γ − 2)(κ − 1),
// plus a constant scatter; and the range the fit was validated on.
struct ReducedParams {
  int model_version = 3;
  double delay_coef[2][5] = {};  // seconds
  double width_coef[2][5] = {};  // seconds
  double dip_coef[2][5] = {};    // 1
  double recover_coef[2][5] = {};  // seconds
  double scatter[2] = {0, 0};
  double f_min = 9, f_max = 13, a_min_m = 3e-3, a_max_m = 5e-3, k_min = 0.2, k_max = 1.8;
  double gamma_max = 1e9;  // validated only up to this Γ = A ω² / g
  std::string source;  // file it came from
  ReducedShape Shape(int seed_type, double gamma, double kappa_g_cm2) const;
};

// models/reduced/params.json in the data folder (circuit/data_dir.h: $SEEDSIM_DATA_DIR,
// the install's share/seedsim, or the source tree).
std::string DefaultReducedParamsPath();
ReducedParams LoadReducedParams(const std::string& path);
void SaveReducedParams(const ReducedParams& p, const std::string& path);

// The generator with an explicit shape (used by the fit).
ForceWaveform RunReducedShape(const ForceRequest& req, const ReducedShape& shape);
// The generator with fitted parameters; sets in_validated_range / range_note.
ForceWaveform RunReducedModel(const ForceRequest& req, const ReducedParams& params);

double Gamma(double freq_hz, double amp_m);

// Features that reach the circuit output, normalised by the weight: |H1..H3|
// and the mean per-cycle maximum of the force after a 2nd-order 40 Hz low-pass.
struct ForceFeatures {
  double h[4] = {0, 0, 0, 0};    // |c_k| / W, k = 0..3 (h[0] = mean / W)
  double phase[4] = {0, 0, 0, 0};
  double lp_peak = 0;            // / W
};
ForceFeatures Features(const ForceWaveform& w, double freq_hz, int first_cycle = 1);

}  // namespace seedsim::dem
