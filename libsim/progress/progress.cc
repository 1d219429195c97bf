#include "progress/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "base/number_format.h"

namespace seedsim::progress {

namespace {
using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string Num(double v) {
  // Whole numbers and anything >= 100 without decimals ("1660", not "1.66e+03").
  if ((std::fabs(v - std::round(v)) < 1e-9 || std::fabs(v) >= 100) && std::fabs(v) < 1e15) return base::FormatFixed(v, 0);
  return base::FormatSignificant(v, 3);
}
std::string Pct(double f) {
  char b[16];
  std::snprintf(b, sizeof b, "%5.1f%%", 100.0 * std::clamp(f, 0.0, 1.0));
  return b;
}
std::string Rate(const Update& u) {
  const double r = u.rate_per_s();
  char b[64];
  if (r <= 0) return "";
  if (r >= 1.0) std::snprintf(b, sizeof b, "%.3g %s/s", r, u.unit.c_str());
  else std::snprintf(b, sizeof b, "%.3g s each", 1.0 / r);
  return b;
}
}  // namespace

std::string FormatDuration(double s) {
  if (!(s >= 0)) return "?";
  char b[32];
  const long t = std::lround(s);
  if (t < 60) std::snprintf(b, sizeof b, "%lds", t);
  else if (t < 3600) std::snprintf(b, sizeof b, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(b, sizeof b, "%ldh%02ldm", t / 3600, (t % 3600) / 60);
  return b;
}

Reporter::Reporter(Callback cb, std::string task, double total, std::string unit)
    : Reporter(std::move(cb), std::move(task), total, std::move(unit), Options{}) {}

Reporter::Reporter(Callback cb, std::string task, double total, std::string unit, Options options)
    : callback_(std::move(cb)), task_(std::move(task)), unit_(std::move(unit)), total_(total), done_(options.done_before),
      options_(options), start_(Clock::now()), last_(start_) {
  std::lock_guard<std::mutex> lock(mutex_);
  Emit(true, false, "");
}

Reporter::~Reporter() { Finish(); }

void Reporter::Advance(double amount, const std::string& note) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += amount;
  Emit(false, false, note);
}

void Reporter::Set(double done, const std::string& note) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = done;
  Emit(false, false, note);
}

void Reporter::Finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  Emit(true, true, "");
}

double Reporter::done() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return done_;
}

void Reporter::Emit(bool force, bool finished, const std::string& note) {
  if (!callback_) return;
  const auto now = Clock::now();
  if (!force && std::chrono::duration<double>(now - last_).count() < options_.min_interval_s) return;
  last_ = now;
  Update u;
  u.task = task_;
  u.unit = unit_;
  u.done = done_;
  u.total = total_;
  u.elapsed_s = Since(start_);
  u.finished = finished;
  u.note = note;
  u.done_before = options_.done_before;
  callback_(u);
}

TextRenderer::TextRenderer() : TextRenderer(Options{}) {}

TextRenderer::TextRenderer(Options o) : options_(o) {
  terminal_ = o.terminal >= 0 ? o.terminal == 1 : (o.stream && ::isatty(::fileno(o.stream)));
}

Callback TextRenderer::AsCallback(std::shared_ptr<TextRenderer> r) {
  return [r](const Update& u) { r->Render(u); };
}

std::string TextRenderer::BarText(const Update& u) const {
  std::string s = u.task + " [";
  const int w = std::max(4, options_.bar_width);
  const int filled = u.total > 0 ? int(std::lround(w * std::clamp(u.fraction(), 0.0, 1.0))) : 0;
  s += std::string(std::size_t(filled), '#') + std::string(std::size_t(w - filled), '-') + "] ";
  if (u.total > 0) s += Pct(u.fraction()) + " " + Num(u.done) + "/" + Num(u.total);
  else s += Num(u.done);
  if (!u.unit.empty()) s += " " + u.unit;
  const std::string rate = Rate(u);
  if (!rate.empty()) s += "  " + rate;
  if (u.finished) s += "  done in " + FormatDuration(u.elapsed_s);
  else if (u.eta_s() >= 0) s += "  ETA " + FormatDuration(u.eta_s());
  return s;
}

std::string TextRenderer::LineText(const Update& u) {
  std::string s = "seedsim: " + u.task + ": ";
  if (u.total > 0) s += Pct(u.fraction()).substr(Pct(u.fraction()).find_first_not_of(' ')) + " (" + Num(u.done) + "/" + Num(u.total);
  else s += "(" + Num(u.done);
  if (!u.unit.empty()) s += " " + u.unit;
  s += ")";
  const std::string rate = Rate(u);
  if (!rate.empty()) s += ", " + rate;
  s += ", elapsed " + FormatDuration(u.elapsed_s);
  if (u.finished) s += ", done";
  else if (u.eta_s() >= 0) s += ", ETA " + FormatDuration(u.eta_s());
  if (!u.note.empty()) s += " [" + u.note + "]";
  return s;
}

void TextRenderer::Render(const Update& u) {
  if (!options_.stream) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (terminal_) {
    std::string s = BarText(u);
    if (s.size() < 100) s += std::string(100 - s.size(), ' ');
    std::fprintf(options_.stream, "\r%s", s.c_str());
    if (u.finished) std::fputc('\n', options_.stream);
    bar_open_ = !u.finished;
    std::fflush(options_.stream);
    return;
  }
  // A non-final update at 100 % is followed by the final one: print only that.
  if (!u.finished && u.total > 0 && u.done >= u.total) return;
  auto last = last_line_elapsed_.find(u.task);
  // A new task (or a restarted one: elapsed went back) always prints.
  const bool first = last == last_line_elapsed_.end() || u.elapsed_s < last->second;
  if (first || u.finished || u.elapsed_s - last->second >= options_.line_interval_s) {
    std::fprintf(options_.stream, "%s\n", LineText(u).c_str());
    std::fflush(options_.stream);
    last_line_elapsed_[u.task] = u.elapsed_s;
  }
  if (u.finished) last_line_elapsed_.erase(u.task);
}

void TextRenderer::Message(const std::string& line) {
  if (!options_.stream) return;
  std::lock_guard<std::mutex> lock(mutex_);
  if (bar_open_) std::fputc('\n', options_.stream);
  bar_open_ = false;
  std::fprintf(options_.stream, "%s\n", line.c_str());
  std::fflush(options_.stream);
}

}  // namespace seedsim::progress
