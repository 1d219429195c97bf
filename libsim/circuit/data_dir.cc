#include "circuit/data_dir.h"

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "base/user_env.h"

// Compiled in by libsim/circuit/CMakeLists.txt.
#ifndef SEEDSIM_SOURCE_DATA_DIR
#define SEEDSIM_SOURCE_DATA_DIR ""
#endif
#ifndef SEEDSIM_BUILD_DIR
#define SEEDSIM_BUILD_DIR ""
#endif
#ifndef SEEDSIM_INSTALLED_DATA_DIR
#define SEEDSIM_INSTALLED_DATA_DIR "/usr/local/share/seedsim"
#endif
#ifndef SEEDSIM_INSTALL_DATA_SUBDIR
#define SEEDSIM_INSTALL_DATA_SUBDIR "share/seedsim"
#endif

namespace seedsim::circuit {

namespace fs = std::filesystem;

namespace {
std::mutex g_package_mutex;  // constant-initialized: usable from other static initializers
// A function-local static: SetPackageDataDir() may run from another object's
// static initializer, before this file's globals would be constructed.
std::string& PackageDir() {
  static std::string dir;
  return dir;
}

fs::path ProgramPath() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

// True when `path` is `dir` or lies below it (both made canonical where they exist).
bool IsUnder(const fs::path& path, const fs::path& dir) {
  if (path.empty() || dir.empty()) return false;
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(path, ec);
  if (ec) return false;
  const fs::path d = fs::weakly_canonical(dir, ec);
  if (ec) return false;
  auto pi = p.begin();
  for (auto di = d.begin(); di != d.end(); ++di, ++pi) {
    if (di->empty()) continue;  // trailing separator
    if (pi == p.end() || *pi != *di) return false;
  }
  return true;
}

bool HoldsData(const std::string& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_directory(fs::path(dir) / "netlists", ec);
}
}  // namespace

void SetPackageDataDir(const std::string& dir) {
  std::lock_guard<std::mutex> lock(g_package_mutex);
  PackageDir() = dir;
}

std::vector<std::string> DataDirCandidates() {
  std::vector<std::string> c;
  auto add = [&c](const std::string& d) {
    if (d.empty()) return;
    for (const std::string& e : c)
      if (e == d) return;
    c.push_back(d);
  };
  const fs::path exe = ProgramPath();
  if (!exe.empty()) add((exe.parent_path().parent_path() / SEEDSIM_INSTALL_DATA_SUBDIR).lexically_normal().string());
  {
    std::lock_guard<std::mutex> lock(g_package_mutex);
    add(PackageDir());
  }
  if (IsUnder(exe, SEEDSIM_BUILD_DIR)) add(SEEDSIM_SOURCE_DATA_DIR);
  add(SEEDSIM_INSTALLED_DATA_DIR);
  return c;
}

std::string DataDir() {
  if (std::string env = base::UserEnv("SEEDSIM_DATA_DIR"); !env.empty()) return env;
  const std::vector<std::string> tried = DataDirCandidates();
  for (const std::string& d : tried)
    if (HoldsData(d)) return d;
  std::string msg = "seedsim data folder (netlists/, models/, calibration/, scenes/) not found; tried:";
  for (const std::string& d : tried) msg += " " + d + ",";
  msg += " none holds netlists/. Set SEEDSIM_DATA_DIR to the folder that holds them (an install's share/seedsim).";
  throw DataDirNotFound(msg);
}

std::string DataPath(const std::string& relative) {
  if (!relative.empty() && relative.front() == '/') return relative;
  return DataDir() + "/" + relative;
}

}  // namespace seedsim::circuit
