#include "circuit/data_dir.h"

#include <cstdlib>

#ifndef SEEDSIM_DEFAULT_DATA_DIR
#define SEEDSIM_DEFAULT_DATA_DIR "."
#endif

namespace seedsim::circuit {

std::string DataDir() {
  const char* env = std::getenv("SEEDSIM_DATA_DIR");
  return env && *env ? env : SEEDSIM_DEFAULT_DATA_DIR;
}

std::string DataPath(const std::string& relative) {
  if (!relative.empty() && relative.front() == '/') return relative;
  return DataDir() + "/" + relative;
}

}  // namespace seedsim::circuit
