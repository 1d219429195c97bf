// seedsim::progress — progress of long work, reported through a callback.
//
// Library code never prints: a long operation takes a progress::Callback (in
// its Options, or as an argument) and reports through a Reporter, which
// throttles the calls. The program decides what to show: the `seedsim`
// program uses TextRenderer (a bar with rate and ETA on a terminal; a plain
// line with percentage and ETA every few seconds otherwise; nothing with
// --quiet).
//
// Use in library code:
//
//   void LongJob(const Options& o) {                   // o.progress: progress::Callback
//     progress::Reporter rep(o.progress, "calibrate", n_items, "readings");
//     for (...) { work(); rep.Advance(); }             // thread-safe; any worker may call it
//     rep.Finish();                                    // also done by the destructor
//   }
//
// Use in a program:
//
//   progress::TextRenderer::Options ro;                // stream = stderr, auto-detects a terminal
//   auto renderer = std::make_shared<progress::TextRenderer>(ro);
//   job_options.progress = renderer->AsCallback();
//
// Nested work (e.g. one DEM run inside a sweep) can report through its own
// Reporter with another task name; TextRenderer shows the latest update.
#pragma once

#include <chrono>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

namespace seedsim::progress {

// One progress report. `done` and `total` are in `unit` (e.g. "readings",
// "s simulated"); total <= 0 means unknown. elapsed_s: wall time since the
// Reporter was created, seconds.
struct Update {
  std::string task;
  std::string unit;
  double done = 0.0;
  double total = 0.0;
  double elapsed_s = 0.0;
  bool finished = false;
  std::string note;  // optional detail of the current item
  double done_before = 0.0;  // done before this run began (resumed work): not part of the rate
  double fraction() const { return total > 0 ? done / total : 0.0; }
  // Items per second so far (this run's); 0 before anything is done.
  double rate_per_s() const {
    return elapsed_s > 0 && done > done_before ? (done - done_before) / elapsed_s : 0.0;
  }
  // Estimated seconds left at the current rate; negative when unknown.
  double eta_s() const { return rate_per_s() > 0 && total > 0 ? (total - done) / rate_per_s() : -1.0; }
};

// Receives updates. May be called from several threads, but never
// concurrently by the same Reporter. An empty Callback disables progress.
using Callback = std::function<void(const Update&)>;

// Reports the progress of one task through a Callback: the first update
// (done = 0) on construction, then at most one update every
// Options::min_interval_s, and always the final one. Thread-safe.
class Reporter {
 public:
  struct Options {
    double min_interval_s = 0.25;  // throttle between two updates, wall-clock seconds
    // Work found done when the task starts (a resumed run): the first update
    // reports done = done_before, and the rate counts only what follows.
    double done_before = 0.0;
  };
  Reporter(Callback callback, std::string task, double total, std::string unit);
  Reporter(Callback callback, std::string task, double total, std::string unit, Options options);
  ~Reporter();  // calls Finish() if it has not been called
  Reporter(const Reporter&) = delete;
  Reporter& operator=(const Reporter&) = delete;

  void Advance(double amount = 1.0, const std::string& note = "");  // done += amount
  void Set(double done, const std::string& note = "");              // done = value
  void Finish();                                                    // the final update (once)
  double done() const;
  bool enabled() const { return static_cast<bool>(callback_); }

 private:
  void Emit(bool force, bool finished, const std::string& note);  // mutex held
  Callback callback_;
  std::string task_, unit_;
  double total_, done_ = 0.0;
  Options options_;
  std::chrono::steady_clock::time_point start_, last_;
  bool finished_ = false;
  mutable std::mutex mutex_;
};

// Formats seconds as "42s", "3m05s" or "1h02m".
std::string FormatDuration(double seconds);

// Renders updates as text on a stream (standard error by default).
//  - terminal (isatty): one line redrawn in place:
//      "calibrate [#########-----------]  45.0% 123/270 readings  2.1 readings/s  ETA 1m10s"
//  - otherwise (CI logs, files): a plain line at the first update, then at most
//    every Options::line_interval_s of elapsed time, and at the end:
//      "seedsim: calibrate: 45.0% (123/270 readings), 2.1 readings/s, elapsed 58s, ETA 1m10s"
// Other messages go through Message(), which ends a bar's line first.
// Thread-safe.
class TextRenderer {
 public:
  struct Options {
    std::FILE* stream = stderr;    // not owned
    int terminal = -1;             // 1: bar, 0: lines, -1: isatty(fileno(stream))
    double line_interval_s = 5.0;  // lines mode: seconds of elapsed time between lines
    int bar_width = 24;            // characters of the bar
  };
  TextRenderer();
  explicit TextRenderer(Options options);
  void Render(const Update& u);
  // Writes one line of text (a newline is added); on a terminal, the bar being
  // drawn is ended first and redrawn by the next update.
  void Message(const std::string& line);
  // A Callback bound to this renderer; keeps it alive.
  static Callback AsCallback(std::shared_ptr<TextRenderer> renderer);
  // The text of one update in each mode (what Render writes, without "\r" or "\n").
  std::string BarText(const Update& u) const;
  static std::string LineText(const Update& u);

 private:
  Options options_;
  bool terminal_ = false;
  bool bar_open_ = false;  // terminal: a bar is drawn on the current line
  std::mutex mutex_;
  std::map<std::string, double> last_line_elapsed_;  // per task
};

}  // namespace seedsim::progress
