// seedsim::montecarlo — the Type A (repeatability) part of the GUM budget and
// the numerical floor of its sensitivity rows.
//
// Every Monte Carlo sample reads with its own sensor-noise seed, while the
// GUM sensitivity runs share one noise seed (kGumNoiseIndex) so that their
// differences hold no noise. Without a repeatability term the GUM budget
// then describes another quantity than Monte Carlo does. The GUM runs
// therefore end with options.repeats readings of the nominal instrument,
// each with its own noise seed and under the conditions of a Monte Carlo
// sample (the ordinary step tolerance): the standard deviation of their
// outputs is the Type A standard uncertainty of one reading, with
// repeats − 1 degrees of freedom (JCGM 100 §4.2), and enters u_c beside the
// Type B rows; ν_eff from Welch–Satterthwaite, k = t_0.975(ν_eff).
//
// GUM task layout (GumTaskCount = 1 + 2p + repeats): task 0 nominal, tasks
// 2i+1 / 2i+2 input i at −/+ u_i, tasks 2p+1 .. 2p+repeats the repeats.
//
// Numerical floor: a sensitivity run pair whose readings differ by less than
// the reading's numerical floor (ReadingFloorV) measures step-sequence jitter,
// not the input: such rows are flagged. The floor is a known figure: 0.01 µV
// for the split reading at the GUM runs' reltol 1e-6
// (tests/split_reading_test.cc), 2 µV for the other reading methods (issue 24).
//
// Thread-safety: pure functions.
#pragma once

#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "montecarlo/tolerance.h"

namespace seedsim::montecarlo {

struct GumRepeatabilityOptions {
  // Readings of the nominal instrument with their own noise seeds; default 5
  // (ν = 4: k = 2.78 if they dominate; more repeats, a smaller k).
  int repeats = 5;
};

// Number of repeats in a plan's GUM runs (0 without GUM runs).
int GumRepeatCount(const MonteCarloPlan& plan, const GumRepeatabilityOptions& options = {});
// The first repeat task (= 1 + 2p).
int GumFirstRepeatTask(const MonteCarloPlan& plan);
// Noise index of GUM task `task`: kGumNoiseIndex for the sensitivity runs,
// kGumNoiseIndex − 1 − r for repeat r.
std::uint64_t GumTaskNoiseIndex(const MonteCarloPlan& plan, int task);

struct TypeA {
  double u = 0.0;      // standard deviation of one reading's output (sample sd of the repeats)
  double mean = NAN;   // of the repeats
  int dof = 0;         // repeats − 1 (0: no estimate)
};
// From the outputs of the repeats (NaN entries ignored).
TypeA RepeatabilityFromOutputs(const std::vector<double>& y);

// Welch–Satterthwaite ν_eff for u_c with one finite-ν component (u_a, ν_a);
// infinity when u_a or ν_a is 0.
double EffectiveDof(double uc, double u_a, int dof_a);
// Welch–Satterthwaite ν_eff = u_c⁴ / Σ u_i⁴/ν_i (JCGM 100 G.4.1) over the
// components with finite degrees of freedom, given as (u_i, ν_i); components
// with ν_i infinite, or u_i = 0, add nothing. Infinity when none remains.
double WelchSatterthwaite(double uc, const std::vector<std::pair<double, double>>& u_and_dof);
// Two-sided 95 % coverage factor t_0.975(ν) (1.96 for ν = ∞).
double CoverageFactor95(double dof);

// The numerical floor of one reading in a GUM sensitivity run, V (standard deviation).
double ReadingFloorV(const MonteCarloPlan& plan);

}  // namespace seedsim::montecarlo
