// seedsim::dem — the force generators' common request and result types, the
// full-DEM generator, and waveform analysis helpers.
#pragma once

#include <complex>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <seedsim/progress/progress.h>

namespace seedsim::dem {

// ForceRequest::warmup_cycles value asking for a warm-up until the bed is stationary.
constexpr int kWarmupUntilStationary = -1;

struct ForceRequest {
  int seed_type = 1;         // 1 or 2
  double freq_hz = 11;       // f
  double amp_m = 0.004;      // A (single amplitude)
  double sma_g_cm2 = 1.0;    // κ, seeds mass per unit area
  double duration_s = 0.5;   // vibrated time written out (after settling and warm-up)
  uint64_t seed = 1;         // random insertion / reduced-model scatter
  double patch_m = 0.02;     // side of the square periodic patch
  double sample_hz = 20000;  // output rate; each sample is the interval average
  // Reduced model only: let the bed carry momentum from one landing to the
  // next (reduced_model.h), so windows of a few cycles scatter around the
  // weight as the full DEM's do. Off by default (see models/reduced/README.md).
  bool stored_momentum = false;
  // Reduced model only: the momentum passed from one landing to the next
  // (the q terms of reduced_model.h, table momentum_sd_rel) without the
  // landing jitter. Where the table has it (thick beds at high Γ, where the
  // bed skips part of a landing and lands harder a cycle later), it is part
  // of what a reading sees, so the pipeline sets it for every reading's
  // record, the expected ones included. stored_momentum implies it.
  bool momentum_transfer = false;
  // Reduced model only: the cycle-to-cycle scatter of the impact's width
  // (reduced_model.h). Off: every landing has the expected shape; with
  // stored_momentum off too, the record is the bed's expected force, which
  // the calibration's fixed-mode readings use (the pipeline sets both).
  bool width_scatter = true;
  // Reduced model only: start the written window in the flight phase, half a
  // cycle after a landing, instead of at the tray's phase 0 (t_s then starts
  // at that phase; floor_z_m = A sin(2π f t_s) still holds). Each whole cycle
  // of the window then holds one whole landing, and the balance over the
  // window holds for every block of whole cycles cut at that phase. The
  // pipeline sets it for readings (see Pipeline's ReadingBlock).
  bool window_in_flight = false;
  // Full model only.
  int spheres_per_seed = 5;  // sub-spheres per clump (1: single sphere)
  int threads = 1;           // 1 or 2; results do not depend on it
  double dt_fraction = 0.2;  // of the Rayleigh time of the smallest sub-sphere
  // Warm-up: vibrated cycles that are not written. kWarmupUntilStationary (the
  // default): whole cycles until the bed is stationary (criterion in
  // RunFullDem's comment below), at least 4 and at most warmup_max_cycles;
  // >= 0: exactly that many cycles (the earlier fixed behaviour).
  int warmup_cycles = kWarmupUntilStationary;
  int warmup_max_cycles = 12;         // cap of the stationary warm-up, cycles (>= 4)
  double warmup_com_tol_rel = 0.05;   // centre-of-mass criterion, relative to the bed's COM height
  double warmup_impulse_tol_rel = 0.10;  // impulse criterion, relative to the weight × 2 cycles
  double direction[3] = {0, 0, 1};  // unit vector of the tray motion
  // Optional sensor footprint (fractions of the patch side, [x0,x1)×[y0,y1)).
  bool sensor = false;
  double sensor_box[4] = {0.25, 0.75, 0.25, 0.75};
};

struct ForceWaveform {
  std::string model;                 // "full" or "reduced"
  double sample_hz = 0;
  std::vector<double> t_s;           // sample interval centres, from the start of the written window
  std::vector<double> floor_z_m;     // tray position at t_s
  std::vector<double> force_n;       // interval-averaged normal force of the seeds on the tray
  std::vector<double> sensor_n;      // same, sensor footprint only (empty if not requested)
  int seed_count = 0;
  double seed_mass_kg = 0;           // total
  double patch_area_m2 = 0;
  double weight_n = 0;
  double mean_force_n = 0;           // over the whole cycles of the written window (exact impulse;
                                     // over the window itself if it is shorter than a cycle)
  int whole_cycles = 0;
  double wall_s = 0;
  // Full model.
  int sphere_count = 0;
  long steps = 0;
  double dt_s = 0;
  double settle_s = 0;               // simulated settling time (not written)
  double sphere_steps_per_s = 0;    // over the whole run (settling included)
  double settle_wall_s = 0;          // wall time of insertion + settling
  double vibrate_wall_s = 0;         // wall time of the vibrated part (warm-up + written)
  double vibrate_sim_s = 0;          // simulated vibrated time
  double vibrate_sphere_steps_per_s = 0;
  double bed_height_m = 0;           // settled: mean body z × 2 (rough)
  int warmup_cycles = 0;             // warm-up cycles actually run before the written window
  bool warmup_stationary = true;     // stationary warm-up: criterion met (false: stopped at the cap);
                                     // fixed warm-up: always true (not checked)
  std::vector<double> warmup_com_m;  // per warm-up cycle: time-mean height of the bed's centre of mass, m
  std::vector<double> warmup_impulse_rel;  // per warm-up cycle: impulse on the tray / (weight × period)
  // Reduced model: false outside the validated range or near unvalidated
  // nodes. Full model: false on a patch too small for the setting
  // (SmallPatchNote). range_note says why.
  bool in_validated_range = true;
  double balance_factor = 1;        // common impulse factor enforcing mean = weight
  std::string range_note;
};

// Full multi-sphere DEM (dem_world.h). Throws std::invalid_argument for bad
// requests and std::runtime_error if the DEM fails. Thread-safe: concurrent
// calls share nothing (each builds its own World).
//
// Stationary warm-up (warmup_cycles = kWarmupUntilStationary): the vibration
// starts from the settled bed; after every whole cycle k >= 4 the last four
// cycles are split into two halves of two cycles (two cycles, so a
// period-2 bed compares like with like), with z̄ the time-mean height of the
// bed's centre of mass above the tray's mean position and j the impulse on the
// tray divided by weight × period, averaged over each half. The bed is
// stationary when both
//   |z̄(last half) − z̄(first half)| <= warmup_com_tol_rel × z̄(last half)  (+ 0.05 mm floor)
//   |j(last half) − j(first half)|  <= warmup_impulse_tol_rel, and |j(4 cycles) − 1| <= 2 warmup_impulse_tol_rel
// hold; the written window then starts at that cycle boundary. At
// warmup_max_cycles it stops anyway (warmup_stationary = false). The cycles run
// and the per-cycle z̄ and j are reported in the result.
// `on_progress` (may be empty) receives two tasks in simulated time, unit
// "ms simulated": "DEM settling" (total: the settling time limit; it usually
// ends earlier) and "DEM vibration" (total: warm-up + written window).
ForceWaveform RunFullDem(const ForceRequest& req);
ForceWaveform RunFullDem(const ForceRequest& req, const progress::Callback& on_progress);

// Thick beds at high Γ on a small periodic patch (models/reduced/README.md,
// "Thick beds at high Γ"). On the default 20 mm patch, and still on 40 mm, a
// bed of κ 1.8 g/cm² at Γ 2.90 and 3.40 skips part of a landing now and then
// and lands the harder a cycle later; inverted through the calibration its
// readings are 2-6 % of reading high. On a 60 mm patch three of the four
// thick-bed settings land every cycle and seed type 2 at 12 Hz / 5 mm skips
// half as much; through the committed tables all read within 0.7 %
// (readings in models/reduced/README.md). The region's other
// edges follow the 20 mm readings: Γ 2.72 at κ 1.8, and κ 1.4 at Γ 3.40,
// read within 1.5 %. The region is measured, not derived.
constexpr double kSkippingGammaMin = 2.85;        // Γ = A (2π f)² / g
constexpr double kSkippingKappaMinGCm2 = 1.55;    // g/cm²
constexpr double kLandingPatchMinM = 0.06;        // the smallest patch measured to land every cycle there
// The note RunFullDem gives such a request (and "" to any other): it names
// the patch and the 60 mm remedy. The pipeline sets it on cached records too.
std::string SmallPatchNote(const ForceRequest& req);

// Number of seeds for κ on the patch: round(κ · L² / m_seed), at least 1.
int SeedCount(int seed_type, double sma_g_cm2, double patch_m);

// --- analysis ---------------------------------------------------------------
// Complex amplitude of harmonic k of f over the first `cycles` whole cycles
// (cycles ≤ 0: all whole cycles): c_k = (2/N) Σ F(t) e^{−i 2π k f t}; k = 0
// gives the mean (not doubled).
std::complex<double> Harmonic(const ForceWaveform& w, double f, int k, int first_cycle = 0,
                              int cycles = 0);
// Output of a 2nd-order Butterworth low-pass (fc Hz, bilinear transform)
// driven by the force; returns the maximum over cycles [first_cycle, end).
double LowPassPeak(const ForceWaveform& w, double f, double fc, int first_cycle);
// The flight phase: the tray phase (fraction of a cycle, in [0, 1)) half a
// cycle after the maximum of the force folded over one cycle of f in 64
// phase bins (the landing). t_s must hold the tray phase: t_s = 0 at the
// tray's phase 0 (floor_z_m = A sin 2π f t_s); a window_in_flight record
// qualifies. Below the flight onset: opposite the force's maximum.
double FlightPhase(const ForceWaveform& w, double f);

// Per-cycle figures over the whole cycles counted from the flight phase, so
// that each cycle holds one whole landing. Cycles from the tray's phase 0
// cut a landing at Γ ≈ 3.4 (the bed lands at phase 0 there) and make the
// per-cycle impulse look far more irregular than the bed is (0.27–1.72 W T
// from phase 0 against 0.95–1.05 W T from the flight phase, 13 Hz / 5 mm,
// κ 1.0); the pipeline cuts readings at this phase too
// (pipeline/reading_block.h). The first cycle starts at the first sample
// at or after that phase.
struct FlightCycles {
  std::size_t first_sample = 0;
  std::vector<double> impulse_w;   // per cycle: mean force / W (impulse / W T)
  // Per cycle: maximum of the force after a 2nd-order 40 Hz Butterworth
  // low-pass (what the envelope detector follows) / W, for the cycles that
  // start at least half a cycle into the record (the filter, started at the
  // record's mean, has settled); their indices in impulse_w start at lp_first.
  std::vector<double> lp_peak_w;
  std::size_t lp_first = 0;
  double mean_w() const;         // mean of impulse_w
  double impulse_sd_w() const;   // sample standard deviation of impulse_w (0 below 2 cycles)
  double lp_peak_cv() const;     // sample sd of lp_peak_w / its mean (0 below 2 cycles)
};
FlightCycles FlightPhaseCycles(const ForceWaveform& w, double f);

// CSV: header "t_s,floor_z_m,force_n[,sensor_force_n]".
void WriteCsv(const ForceWaveform& w, const std::string& path);

}  // namespace seedsim::dem
