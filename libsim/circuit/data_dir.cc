#include "circuit/data_dir.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>

#ifndef SEEDSIM_DEFAULT_DATA_DIR
#define SEEDSIM_DEFAULT_DATA_DIR "."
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
std::string ProgramDir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}
bool HoldsData(const std::string& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_directory(fs::path(dir) / "netlists", ec);
}
}  // namespace

std::vector<std::string> DataDirCandidates() {
  std::vector<std::string> c;
  const std::string prog = ProgramDir();
  if (!prog.empty()) c.push_back((fs::path(prog).parent_path() / SEEDSIM_INSTALL_DATA_SUBDIR).lexically_normal().string());
  c.push_back(SEEDSIM_DEFAULT_DATA_DIR);
  c.push_back(SEEDSIM_INSTALLED_DATA_DIR);
  return c;
}

std::string DataDir() {
  const char* env = std::getenv("SEEDSIM_DATA_DIR");
  if (env && *env) return env;
  for (const std::string& d : DataDirCandidates())
    if (HoldsData(d)) return d;
  return SEEDSIM_DEFAULT_DATA_DIR;
}

std::string DataPath(const std::string& relative) {
  if (!relative.empty() && relative.front() == '/') return relative;
  return DataDir() + "/" + relative;
}

}  // namespace seedsim::circuit
