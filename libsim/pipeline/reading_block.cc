#include "pipeline/reading_block.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace seedsim::pipeline {

ReadingBlockResult ReadingBlock(const dem::ForceWaveform& record, double freq_hz, int cycles) {
  ReadingBlockResult b;
  const double rate = record.sample_hz;
  const std::size_t n = std::size_t(std::llround(cycles / freq_hz * rate));
  const std::size_t total = record.force_n.size();
  std::size_t i0 = 0;
  if (record.t_s.size() == total && total >= n + std::size_t(std::ceil(rate / freq_hz))) {
    // The landing is the maximum of the cycle-folded force; the block starts half a cycle later.
    const double start_phase = dem::FlightPhase(record, freq_hz);
    // How far into its first cycle the record's start lies from that phase
    // (cycles); within 2 % of a cycle either way, the record's start is taken.
    const double at = record.t_s.front() * freq_hz;
    double ahead = start_phase - (at - std::floor(at));
    ahead -= std::floor(ahead);
    if (ahead > 0.02 && ahead < 0.98) {
      const double t_start = record.t_s.front() + ahead / freq_hz;
      while (i0 < total && record.t_s[i0] < t_start) ++i0;
      if (i0 + n > total) i0 = 0;
    }
    // Far above the calibrated range (Γ ≳ 4) the bed stays in flight for
    // more than a cycle, and a block cut after a landing can miss the next
    // one altogether: when a cycle counted from that phase carries less
    // than a tenth of the record's mean impulse, the block is the record's
    // first or last whole cycles, whichever carries more of its landings.
    if (i0 > 0) {
      const double per_cycle = rate / freq_hz;
      double all = 0.0;
      for (double f : record.force_n) all += f;
      const double mean_per_cycle = all / double(total) * per_cycle;
      for (double from = double(i0); from + per_cycle <= double(total) + 1e-9; from += per_cycle) {
        double sum = 0.0;
        for (auto i = std::size_t(std::ceil(from)); i < total && double(i) < from + per_cycle; ++i) sum += record.force_n[i];
        if (sum < 0.1 * mean_per_cycle) {
          const auto one = std::size_t(std::llround(per_cycle));
          double head = 0.0, tail = 0.0;
          for (std::size_t i = 0; i < n && i < total; ++i) head += record.force_n[i];
          for (std::size_t i = one; i < one + n && i < total; ++i) tail += record.force_n[i];
          i0 = one + n <= total && tail > head ? one : 0;
          break;
        }
      }
    }
  }
  dem::ForceWaveform& w = b.force;
  w = record;
  auto cut = [&](std::vector<double>& v) {
    if (v.size() < i0 + n) return;  // a column the record does not have in full stays as it is
    v = std::vector<double>(v.begin() + std::ptrdiff_t(i0), v.begin() + std::ptrdiff_t(i0 + n));
  };
  cut(w.force_n);
  cut(w.floor_z_m);
  cut(w.sensor_n);
  cut(w.t_s);
  b.first_sample = i0;
  b.start_s = w.t_s.empty() ? 0.0 : w.t_s.front() - 0.5 / rate;
  for (double& t : w.t_s) t -= b.start_s;
  w.whole_cycles = cycles;
  double sum = 0.0;
  for (double f : w.force_n) sum += f;
  if (!w.force_n.empty()) w.mean_force_n = sum / double(w.force_n.size());
  return b;
}

}  // namespace seedsim::pipeline
