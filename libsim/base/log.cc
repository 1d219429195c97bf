#include "base/log.h"

#include <atomic>
#include <mutex>

namespace seedsim::log {

namespace {

std::mutex g_mutex;
Sink g_sink;                           // guarded by g_mutex
std::atomic<int> g_min_level{100};     // > every level: nothing enabled until a sink is set

}  // namespace

void SetSink(Sink sink, Level min_level) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_min_level = sink ? int(min_level) : 100;
  g_sink = std::move(sink);
}

bool Enabled(Level level) { return int(level) >= g_min_level.load(std::memory_order_relaxed); }

void Write(Level level, const std::string& message) {
  if (!Enabled(level)) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_sink) g_sink(level, message);
}

}  // namespace seedsim::log
