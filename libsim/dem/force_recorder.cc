#include "force_recorder.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace seedsim::dem {

ForceRecorder::ForceRecorder(double sample_hz, double t0, int channels)
    : rate_(sample_hz), t0_(t0), channels_(channels), impulse_(channels) {
  if (!(sample_hz >= 1e3 && sample_hz <= 1e6)) throw std::invalid_argument("sample rate out of range");
  if (channels < 1) throw std::invalid_argument("channels must be >= 1");
}

void ForceRecorder::Add(double t, double dt, const double* force) {
  // Work in units of sample intervals relative to t0.
  double a = (t - t0_) * rate_, b = (t + dt - t0_) * rate_;
  if (b <= 0) return;
  a = std::max(a, 0.0);
  while (a < b) {
    const long k = static_cast<long>(std::floor(a));
    const double e = std::min(b, static_cast<double>(k + 1));
    const double w = (e - a) / rate_;  // seconds of this step inside sample k
    for (int c = 0; c < channels_; ++c) {
      auto& v = impulse_[c];
      if (static_cast<long>(v.size()) <= k) v.resize(k + 1, 0.0);
      v[k] += force[c] * w;
    }
    a = e;
  }
}

std::vector<double> ForceRecorder::Samples(int channel, double t_end) const {
  const auto& v = impulse_.at(channel);
  const long n = std::min<long>(static_cast<long>(v.size()),
                                static_cast<long>(std::floor((t_end - t0_) * rate_ + 1e-6)));
  std::vector<double> out(std::max<long>(n, 0));
  for (long k = 0; k < n; ++k) out[k] = v[k] * rate_;
  return out;
}

double ForceRecorder::Impulse(int channel, double a, double b) const {
  // Exact for boundaries on sample edges; linear within a sample otherwise
  // (callers use whole-cycle windows, see full_model.cc, which track exactly).
  const auto& v = impulse_.at(channel);
  double s = 0;
  const double ka = (a - t0_) * rate_, kb = (b - t0_) * rate_;
  for (long k = std::max<long>(0, static_cast<long>(std::floor(ka)));
       k < static_cast<long>(v.size()) && k < kb; ++k) {
    const double lo = std::max(ka, static_cast<double>(k)), hi = std::min(kb, static_cast<double>(k + 1));
    if (hi > lo) s += v[k] * (hi - lo);
  }
  return s;
}

}  // namespace seedsim::dem
