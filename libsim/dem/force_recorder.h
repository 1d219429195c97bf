// seedsim::dem::ForceRecorder — samples a piecewise-constant force history
// (one value per DEM step) at a fixed rate. Each sample is the AVERAGE force
// over its interval [t0 + k/R, t0 + (k+1)/R): the recorder accumulates impulse
// and splits a step that straddles a sample boundary, so an impact shorter
// than a sample is never missed and Σ sample·(1/R) equals the impulse exactly.
#pragma once

#include <cstddef>
#include <vector>

namespace seedsim::dem {

class ForceRecorder {
 public:
  // sample_hz must be in [1e3, 1e6]; the CLI restricts it to 5–200 kHz (as the scene key force.sample_hz).
  ForceRecorder(double sample_hz, double t0, int channels = 1);
  // Force values (one per channel) held constant over [t, t + dt).
  void Add(double t, double dt, const double* force);
  void Add(double t, double dt, double force) { Add(t, dt, &force); }
  // Samples completed up to time t_end (partial last interval dropped).
  std::vector<double> Samples(int channel, double t_end) const;
  // Exact impulse accumulated over [a, b) (b ≤ last time added).
  double Impulse(int channel, double a, double b) const;
  double sample_hz() const { return rate_; }
  double t0() const { return t0_; }

 private:
  double rate_, t0_;
  int channels_;
  std::vector<std::vector<double>> impulse_;  // per channel, per sample interval
};

}  // namespace seedsim::dem
