// seedsim::spice::StepLimiter — how far ngspice may step across a sampled
// (piecewise-linear) waveform fed through an EXTERNAL source.
//
// ngspice's own error control cannot see an EXTERNAL source: it asks for the
// value at each time point and treats the input as the straight line (chord)
// between two points. Across a step [t, t + d] the chord differs from the
// sampled waveform only through the slope changes ("kinks") at the samples
// strictly inside (t, t + d). A kink k at distance a from t inside a step of
// length d puts the waveform k·a·(d − a)/d ≤ k·d/4 off the chord, and the
// deviations of several kinks add at most linearly, so
//
//     max |waveform − chord| ≤ (Σ kinks strictly inside) · d / 4.       (1)
//
// MaxStep returns the longest step not above the proposal for which the
// bound (1) stays within the tolerance. By construction:
//  - every sample strictly inside the step counts, a single one included;
//  - a step that ends exactly on a sample does not count that sample, so the
//    step to the next sample is always allowed (the waveform is a straight
//    line up to it): the limiter never returns less than min(proposal,
//    distance to the next sample), and never creates step ladders shorter
//    than the sample spacing;
//  - the bound is monotone in d, so a step that ngspice later shortens (a
//    rejected time point) still meets it.
// Samples closer than 1e-7 sample spacings ahead of t count as reached (the
// time ngspice adds up after landing on a sample is rounded).
//
// Thread-safety: const methods may be called concurrently.
#pragma once

#include <cstddef>
#include <vector>

#include "spice/engine.h"

namespace seedsim::spice {

class StepLimiter {
 public:
  StepLimiter() = default;
  // Takes the waveform (samples values[i] at t0_s + i·dt_s, V); the tolerance
  // is rel_tol × (max − min of the values), or rel_tol V when they are constant.
  StepLimiter(Waveform waveform, double rel_tol);

  // Longest step from t_s, at most proposed_s, meeting the bound (1).
  double MaxStep(double t_s, double proposed_s) const;

  // The bound (1) for a step [t_s, t_s + d_s] (same units as the values).
  double DeviationBound(double t_s, double d_s) const;

  // The exact maximum |waveform − chord| over [t_s, t_s + d_s] (for tests
  // and diagnostics: O(samples inside)).
  double ChordDeviation(double t_s, double d_s) const;

  double tolerance() const { return tolerance_; }
  const Waveform& waveform() const { return waveform_; }

 private:
  // Index of the first sample strictly after t_s (with the 1e-7 rounding margin).
  std::size_t FirstSampleAfter(double t_s) const;

  Waveform waveform_;
  std::vector<double> kink_;                     // |slope change| at sample i (unit/s); 0 at the ends
  double tolerance_ = 0.0;
};

}  // namespace seedsim::spice
