#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <vector>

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

namespace {
// The force through a 2nd-order Butterworth low-pass (fc Hz; bilinear
// transform with prewarping), started from the record's mean to shorten the
// transient: one output sample per input sample.
std::vector<double> ButterworthLowPass(const ForceWaveform& w, double fc) {
  const double R = w.sample_hz;
  const double K = std::tan(kPi * fc / R), q = std::sqrt(2.0);
  const double norm = 1.0 / (1 + q * K + K * K);
  const double b0 = K * K * norm, a1 = 2 * (K * K - 1) * norm, a2 = (1 - q * K + K * K) * norm;
  double mean = 0;
  for (double v : w.force_n) mean += v;
  mean /= double(std::max<size_t>(1, w.force_n.size()));
  double x1 = mean, x2 = mean, y1 = mean, y2 = mean;
  std::vector<double> y(w.force_n.size());
  for (size_t n = 0; n < w.force_n.size(); ++n) {
    const double x = w.force_n[n];
    y[n] = b0 * x + 2 * b0 * x1 + b0 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y[n];
  }
  return y;
}
}  // namespace

double LowPassPeak(const ForceWaveform& w, double f, double fc, int first_cycle) {
  const std::vector<double> y = ButterworthLowPass(w, fc);
  const auto start = static_cast<size_t>(std::ceil(first_cycle / f * w.sample_hz));
  double peak = -1e300;
  for (size_t n = start; n < y.size(); ++n) peak = std::max(peak, y[n]);
  return peak;
}

double FlightPhase(const ForceWaveform& w, double f) {
  constexpr int kBins = 64;
  std::vector<double> fold(kBins, 0.0);
  std::vector<int> count(kBins, 0);
  const bool timed = w.t_s.size() == w.force_n.size();
  for (std::size_t i = 0; i < w.force_n.size(); ++i) {
    const double cycles_in = (timed ? w.t_s[i] : (i + 0.5) / w.sample_hz) * f;
    const int bin = std::min(kBins - 1, int((cycles_in - std::floor(cycles_in)) * kBins));
    fold[std::size_t(bin)] += w.force_n[i];
    ++count[std::size_t(bin)];
  }
  std::size_t peak = 0;
  for (std::size_t k = 1; k < kBins; ++k)
    if (count[k] && (!count[peak] || fold[k] * count[peak] > fold[peak] * count[k])) peak = k;
  const double phase = (double(peak) + 0.5) / kBins + 0.5;
  return phase - std::floor(phase);
}

double FlightCycles::mean_w() const {
  double m = 0;
  for (double x : impulse_w) m += x;
  return impulse_w.empty() ? 0.0 : m / double(impulse_w.size());
}

namespace {
double RelativeSd(const std::vector<double>& v, bool relative) {
  if (v.size() < 2) return 0.0;
  double m = 0, ss = 0;
  for (double x : v) m += x / double(v.size());
  for (double x : v) ss += (x - m) * (x - m);
  const double sd = std::sqrt(ss / double(v.size() - 1));
  return relative ? (m > 0 ? sd / m : 0.0) : sd;
}
}  // namespace

double FlightCycles::impulse_sd_w() const { return RelativeSd(impulse_w, false); }
double FlightCycles::lp_peak_cv() const { return RelativeSd(lp_peak_w, true); }

FlightCycles FlightPhaseCycles(const ForceWaveform& w, double f) {
  FlightCycles out;
  const double R = w.sample_hz;
  const std::size_t total = w.force_n.size();
  if (total == 0 || R <= 0 || f <= 0 || w.weight_n <= 0) return out;
  const bool timed = w.t_s.size() == total;
  // Record time of sample n's start: n / R; tray phase at it from t_s.
  const double t_first = timed ? w.t_s.front() - 0.5 / R : 0.0;
  const double at = t_first * f;
  double ahead = FlightPhase(w, f) - (at - std::floor(at));
  ahead -= std::floor(ahead);
  // Within 2 % of a cycle either way, the record's start is taken (as
  // pipeline::ReadingBlock does).
  if (ahead > 0.02 && ahead < 0.98) out.first_sample = std::min(total, std::size_t(std::ceil(ahead / f * R - 1e-9)));
  const double t0 = out.first_sample / R, T = 1.0 / f, end = total / R;
  const int cycles = int(std::floor((end - t0) * f + 1e-9));
  out.impulse_w.assign(std::size_t(std::max(0, cycles)), 0.0);
  for (int c = 0; c < cycles; ++c) {
    const double a = t0 + c * T, b = t0 + (c + 1) * T;
    double s = 0;
    for (long n = long(std::floor(a * R)); n < long(std::ceil(b * R)) && n < long(total); ++n) {
      const double lo = std::max(a, n / R), hi = std::min(b, (n + 1) / R);
      if (hi > lo) s += w.force_n[std::size_t(n)] * (hi - lo);
    }
    out.impulse_w[std::size_t(c)] = s / T / w.weight_n;
  }
  // The 40 Hz low-pass, started at the record's mean (as Features()); the
  // cycles that start under half a cycle into the record are its settling.
  int lp_first = 0;
  while (lp_first < cycles && t0 + lp_first * T < 0.5 * T - 1e-12) ++lp_first;
  out.lp_first = std::size_t(lp_first);
  if (cycles - lp_first < 1) return out;
  const std::vector<double> y = ButterworthLowPass(w, 40.0);
  std::vector<double> peak(std::size_t(cycles), -1e300);
  for (std::size_t n = 0; n < total; ++n) {
    const double c = std::floor(((n + 0.5) / R - t0) * f);
    if (c >= lp_first && c < cycles) peak[std::size_t(c)] = std::max(peak[std::size_t(c)], y[n]);
  }
  for (int c = lp_first; c < cycles; ++c) out.lp_peak_w.push_back(peak[std::size_t(c)] / w.weight_n);
  return out;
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
