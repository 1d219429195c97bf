// A small progress reporter for `seedsim montecarlo` (self-contained, so it
// can be swapped for a shared one): on a terminal a bar with rate and ETA
// redrawn in place; otherwise (CI logs) a plain line every few seconds.
// Writes to standard error only. Not thread-safe.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace seedsim::app {

class McProgress {
 public:
  McProgress(std::string label, bool terminal, double line_every_s = 5.0)
      : label_(std::move(label)), terminal_(terminal), every_s_(line_every_s), start_(Clock::now()), last_(start_) {}

  void Update(std::uint64_t done, std::uint64_t total, std::uint64_t failed) {
    if (first_) {
      first_ = false;
      base_ = done;  // already stored (resume): not part of the rate
    }
    const auto now = Clock::now();
    const double t = std::chrono::duration<double>(now - start_).count();
    const double since = std::chrono::duration<double>(now - last_).count();
    const bool final = done >= total;
    if (!terminal_ && since < every_s_ && !final) return;
    if (terminal_ && since < 0.2 && !final) return;
    last_ = now;
    const double rate = t > 0 ? double(done - base_) / t : 0.0;
    const double eta = rate > 0 ? double(total - done) / rate : 0.0;
    char tail[160];
    std::snprintf(tail, sizeof tail, "%llu/%llu  %.2f/s  ETA %s  failed %llu", static_cast<unsigned long long>(done),
                  static_cast<unsigned long long>(total), rate, Eta(rate > 0 ? eta : -1).c_str(),
                  static_cast<unsigned long long>(failed));
    if (terminal_) {
      const int width = 30;
      const int fill = total ? int(double(width) * double(done) / double(total)) : width;
      std::string bar(std::size_t(fill), '#');
      bar.resize(width, '.');
      std::fprintf(stderr, "\r%s [%s] %s\x1b[K", label_.c_str(), bar.c_str(), tail);
      if (final) std::fprintf(stderr, "\n");
    } else {
      std::fprintf(stderr, "%s: %s\n", label_.c_str(), tail);
    }
    std::fflush(stderr);
  }

  // Before a log line on a terminal: end the bar's line.
  void Break() {
    if (terminal_ && !first_) std::fprintf(stderr, "\n");
  }

 private:
  using Clock = std::chrono::steady_clock;
  static std::string Eta(double s) {
    if (s < 0) return "--";
    char b[32];
    const long v = long(s + 0.5);
    if (v >= 3600) std::snprintf(b, sizeof b, "%ldh%02ldm", v / 3600, (v % 3600) / 60);
    else std::snprintf(b, sizeof b, "%ldm%02lds", v / 60, v % 60);
    return b;
  }
  std::string label_;
  bool terminal_;
  double every_s_;
  Clock::time_point start_, last_;
  bool first_ = true;
  std::uint64_t base_ = 0;
};

}  // namespace seedsim::app
