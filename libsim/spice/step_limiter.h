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
// Filtered mode (filter_tau_s > 0). A circuit that low-pass filters its
// input with a time constant τ responds to the chord error e(t) only through
//     A(t) = ∫ e^{−(t−s)/τ} e(s) ds,                                    (2)
// its output error being gain·A/τ. The bound (1) keeps |e| ≤ tol and so
// |A| ≤ tol·τ; but e alternates in sign where the waveform rings (a sensor's
// natural frequency far above τ's corner) and (2) cancels it. The filtered
// mode keeps |A| ≤ tol·τ directly: it tracks A over the accepted steps
// (AcceptedTo), and allows the longest step (among the samples up to the
// proposal, or the proposal itself) after which |A| stays within the
// bound. The chord error of a step is its exact signed area (prefix
// integrals of the waveform). The next sample is always allowed. ngspice may
// still shorten a step after the limiter; the next AcceptedTo books the step
// as taken, so A stays exact.
//
// Thread-safety: const methods may be called concurrently; AcceptedTo and
// Restart change the filtered state.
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
  StepLimiter(Waveform waveform, double rel_tol, double filter_tau_s = 0.0);

  // Filtered mode: forget the accumulated error (a new transient from t_s).
  void Restart(double t_s);
  // Filtered mode: the step from the last accepted time to t_s was taken.
  void AcceptedTo(double t_s);
  // The step to take from t_s (the last accepted time): MaxStep in peak
  // mode, the filtered rule otherwise.
  double Limit(double t_s, double proposed_s);
  // Filtered mode: the signed chord-error area of [t_s, t_s + d_s] (unit·s)
  // and the current accumulated error A (unit·s).
  double ChordErrorArea(double t_s, double d_s) const;
  double accumulated_area() const { return area_; }
  bool filtered() const { return filter_tau_s_ > 0.0; }

  // Longest step from t_s, at most proposed_s, meeting the bound (1).
  double MaxStep(double t_s, double proposed_s) const;

  // The bound (1) for a step [t_s, t_s + d_s] (same units as the values).
  double DeviationBound(double t_s, double d_s) const;

  // The exact maximum |waveform − chord| over [t_s, t_s + d_s] (for tests
  // and diagnostics: O(samples inside)).
  double ChordDeviation(double t_s, double d_s) const;

  double tolerance() const { return tolerance_; }
  // Replaces the allowed deviation (same units as the values; > 0).
  void set_tolerance(double tolerance) { tolerance_ = tolerance; }
  // max − min of the values (0 for an empty or constant waveform).
  double range() const { return range_; }
  const Waveform& waveform() const { return waveform_; }

 private:
  // Index of the first sample strictly after t_s (with the 1e-7 rounding margin).
  std::size_t FirstSampleAfter(double t_s) const;

  double Integral(double t_s) const;  // ∫ waveform from t0 to t_s

  Waveform waveform_;
  std::vector<double> kink_;
  std::vector<double> prefix_;  // ∫ waveform from t0 to sample i (filtered mode)
  double filter_tau_s_ = 0.0;
  double area_ = 0.0;           // A at t_last_
  double t_last_ = 0.0;                     // |slope change| at sample i (unit/s); 0 at the ends
  double tolerance_ = 0.0;
  double range_ = 0.0;
};

}  // namespace seedsim::spice
