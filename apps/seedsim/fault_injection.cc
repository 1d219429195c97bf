#include "seedsim/fault_injection.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>
#include <string>

#include "seedsim/exit_codes.h"

namespace seedsim::app {

namespace {

std::set<std::int64_t> IndexList(const char* name) {
  std::set<std::int64_t> s;
  const char* v = std::getenv(name);
  if (!v) return s;
  std::stringstream in(v);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (item.empty()) continue;
    std::size_t used = 0;
    try {
      s.insert(std::stoll(item, &used));
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size()) throw UsageError(std::string(name) + " wants comma-separated sample indices, got '" + v + "'");
  }
  return s;
}

}  // namespace

std::function<void(std::int64_t)> FaultInjectionFromEnvironment() {
  const std::set<std::int64_t> hang = IndexList("SEEDSIM_TEST_HANG_SAMPLES");
  const std::set<std::int64_t> crash = IndexList("SEEDSIM_TEST_CRASH_SAMPLES");
  const char* once = std::getenv("SEEDSIM_TEST_CRASH_ONCE_DIR");
  if (hang.empty() && crash.empty()) return {};
  const std::string once_dir = once ? once : "";
  return [hang, crash, once_dir](std::int64_t index) {
    if (hang.count(index))
      while (true) ::pause();
    if (!crash.count(index)) return;
    if (!once_dir.empty()) {
      const std::filesystem::path marker = std::filesystem::path(once_dir) / ("crashed-" + std::to_string(index));
      if (std::filesystem::exists(marker)) return;
      if (std::FILE* f = std::fopen(marker.c_str(), "w")) std::fclose(f);
    }
    std::abort();
  };
}

}  // namespace seedsim::app
