#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "force_model.h"
#include "materials.h"

namespace seedsim::dem {

std::complex<double> Harmonic(const ForceWaveform& w, double f, int k, int first_cycle, int cycles) {
  const double R = w.sample_hz;
  const int total = static_cast<int>(std::floor(w.force_n.size() / R * f + 1e-9));
  if (cycles <= 0) cycles = total - first_cycle;
  if (first_cycle < 0 || cycles <= 0 || first_cycle + cycles > total)
    throw std::invalid_argument("Harmonic: window outside the waveform");
  const double t0 = first_cycle / f, t1 = (first_cycle + cycles) / f;
  // Interval averages integrated exactly against e^{−iωt} over each interval
  // (clipped to the window), so the result is exact for a piecewise-constant force.
  const double om = 2 * kPi * k * f;
  std::complex<double> s = 0;
  const long n0 = static_cast<long>(std::floor(t0 * R)), n1 = static_cast<long>(std::ceil(t1 * R));
  for (long n = n0; n < n1 && n < static_cast<long>(w.force_n.size()); ++n) {
    const double a = std::max(t0, n / R), b = std::min(t1, (n + 1) / R);
    if (b <= a) continue;
    if (k == 0) {
      s += w.force_n[n] * (b - a);
    } else {
      // ∫ e^{−iωt} dt = (e^{−iωa} − e^{−iωb}) / (iω)
      const std::complex<double> ea = std::polar(1.0, -om * a), eb = std::polar(1.0, -om * b);
      s += w.force_n[n] * (ea - eb) / std::complex<double>(0, om);
    }
  }
  const double T = t1 - t0;
  return (k == 0 ? 1.0 : 2.0) * s / T;
}

double LowPassPeak(const ForceWaveform& w, double f, double fc, int first_cycle) {
  // 2nd-order Butterworth, bilinear transform with prewarping.
  const double R = w.sample_hz;
  const double K = std::tan(kPi * fc / R);
  const double q = std::sqrt(2.0);
  const double norm = 1.0 / (1 + q * K + K * K);
  const double b0 = K * K * norm, b1 = 2 * b0, b2 = b0;
  const double a1 = 2 * (K * K - 1) * norm, a2 = (1 - q * K + K * K) * norm;
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0, peak = -1e300;
  // Start from the mean to shorten the transient.
  double mean = 0;
  for (double v : w.force_n) mean += v;
  mean /= std::max<size_t>(1, w.force_n.size());
  x1 = x2 = y1 = y2 = mean;
  const long start = static_cast<long>(std::ceil(first_cycle / f * R));
  for (long n = 0; n < static_cast<long>(w.force_n.size()); ++n) {
    const double x = w.force_n[n];
    const double y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    if (n >= start) peak = std::max(peak, y);
  }
  return peak;
}

void WriteCsv(const ForceWaveform& w, const std::string& path) {
  std::FILE* fp = std::fopen(path.c_str(), "w");
  if (!fp) throw std::runtime_error("cannot write " + path);
  const bool s = !w.sensor_n.empty();
  std::fprintf(fp, s ? "t_s,floor_z_m,force_n,sensor_force_n\n" : "t_s,floor_z_m,force_n\n");
  for (size_t k = 0; k < w.force_n.size(); ++k) {
    if (s)
      std::fprintf(fp, "%.9g,%.9g,%.9g,%.9g\n", w.t_s[k], w.floor_z_m[k], w.force_n[k], w.sensor_n[k]);
    else
      std::fprintf(fp, "%.9g,%.9g,%.9g\n", w.t_s[k], w.floor_z_m[k], w.force_n[k]);
  }
  if (std::fclose(fp) != 0) throw std::runtime_error("error writing " + path);
}

}  // namespace seedsim::dem
