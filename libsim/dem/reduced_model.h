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
//     Tabulated per (Γ, κ) node and fitted so that the per-cycle maximum of
//     the 40 Hz low-passed force (what the circuit's envelope detector sees)
//     scatters from cycle to cycle as much as the full DEM's does;
//   * momentum transfer (with ForceRequest::momentum_transfer, which the
//     pipeline sets for every reading's record, or stored_momentum): the q
//     terms below alone, momentum_sd tabulated per node. 0 everywhere in the
//     committed params.json; models/reduced/params_transfer.json has it at the
//     thick beds at high Γ, where the bed skips part of a landing now and then
//     and lands the harder a cycle later (fitted to full-DEM readings by
//     bench/transfer_fit.cc);
//   * stored momentum (only with ForceRequest::stored_momentum): the bed
//     carries momentum from one cycle to the next, so single cycles deliver
//     more or less than W T and the mean over n cycles scatters as 1/n. Two
//     mechanisms: each landing pulse shifted in time by a normal draw of
//     standard deviation landing_jitter_s (irregular landings: the impulse
//     moves across cycle boundaries, its peak stays), and momentum passed
//     from one landing to the next (momentum_sd, the pulse areas change).
//     The fit (bench/dem_fit.cc) uses the jitter: the full DEM's per-cycle
//     impulse spreads widely at high Γ while its low-passed peak hardly
//     scatters, which the area transfer cannot give.
// Momentum balance is exact by construction: the impulses are rescaled by one
// common factor so that the impulse over the whole cycles of the written
// window equals M g × that time (the factor is ≈ 1 on the attractor and is
// reported); with stored momentum, up to the momentum stored at the window's
// two ends. Every function here is thread-safe (no shared state); the same
// request and seed give the same numbers.
#pragma once

#include <string>
#include <vector>

#include <seedsim/dem/force_model.h>

namespace seedsim::dem {

struct ReducedShape {
  double delay_s = 0;
  double width_s = 0.5e-3;
  double dip = 0;           // contact force right after landing is (1 − dip) × the in-contact law
  double recover_s = 1e-3;  // ... recovering linearly over recover_s; the missing momentum arrives as a hump
  double scatter = 0;
  double momentum_sd = 0;   // stored momentum per landing, relative to W T (used if ForceRequest::stored_momentum)
  double landing_jitter_s = 0;  // sd of each landing pulse's time shift, s (used if ForceRequest::stored_momentum)
};

// Fitted parameters (model version 5): for each seed type, delay, width, dip
// and recovery time tabulated on a grid of nodes in (Γ, κ) — one node per
// full-DEM training point — and interpolated bilinearly between them
// (constant beyond the outer nodes), with the width scatter σ tabulated the same way; and the
// range the fit was validated on. A table instead of a polynomial: the bed's
// regimes change sharply with Γ (flight onset, delayed landings, broadened
// impacts from Γ ≈ 2.7, irregular and period-doubled landings near 3.4), which
// a low-order polynomial in Γ cannot follow. Read-only after loading:
// Shape() may be called from any number of threads.
struct ReducedParams {
  int model_version = 5;
  std::vector<double> gamma_nodes;  // increasing, 1 (dimensionless)
  std::vector<double> kappa_nodes;  // increasing, g/cm²
  // [seed type 0/1][gamma node][kappa node]
  std::vector<std::vector<double>> delay_s[2], width_s[2], dip[2], recover_s[2];
  std::vector<std::vector<double>> momentum_sd[2];  // relative to W T
  std::vector<std::vector<double>> width_scatter[2];  // relative pulse-width scatter σ, 1
  std::vector<std::vector<double>> landing_jitter_s[2];  // landing-time jitter, s
  // 1 at a node where the expected force is known not to hold, 0 elsewhere;
  // empty if the file has none (then no node is). Marked by the fit: nodes
  // whose own shape fit failed (cost > 0.1; they borrow a neighbour's shape)
  // and the thick beds at high Γ (κ 1.8 at Γ 2.90 and 3.40), where 64-cycle
  // full-DEM readings read 2-6 % of reading above the expected force's.
  // bench/transfer_fit.cc clears the nodes it fits a momentum transfer at
  // (params_transfer.json has none left).
  std::vector<std::vector<double>> unvalidated[2];
  double f_min = 9, f_max = 13, a_min_m = 3e-3, a_max_m = 5e-3, k_min = 0.2, k_max = 1.8;
  double gamma_max = 1e9;  // validated only up to this Γ = A ω² / g
  std::string source;  // file it came from
  ReducedShape Shape(int seed_type, double gamma, double kappa_g_cm2) const;
  // The interpolation weight of unvalidated nodes at (Γ, κ), in [0, 1].
  double UnvalidatedWeight(int seed_type, double gamma, double kappa_g_cm2) const;
};

// RunReducedModel flags a request (in_validated_range = false) whose
// UnvalidatedWeight exceeds this. The shape fit marks κ 1.8 at Γ >= 2.85,
// where full-DEM readings on its 20 mm patch (64 cycles) read +2.1 … +6.0 %
// (both seed types), while 8-cycle ones at seed type 1, 13 Hz / 5 mm, κ 1.4
// (weight 0.57) read within −0.1 … +1.5 %; 0.75 puts the line at κ ≈ 1.55 on
// the nodes. The committed table has no marked node: validated on a 60 mm
// patch, three of those nodes read as the expected force does and the fourth
// carries a fitted momentum transfer (models/reduced/README.md).
constexpr double kUnvalidatedWeightFlag = 0.75;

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
  double lp_peak_cv = 0;         // cycle-to-cycle relative standard deviation of those maxima, 1
};
ForceFeatures Features(const ForceWaveform& w, double freq_hz, int first_cycle = 1);

}  // namespace seedsim::dem
