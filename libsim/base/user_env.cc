#include "base/user_env.h"

#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace seedsim::base {

namespace {

constexpr const char* kDocumented[] = {"SEEDSIM_DATA_DIR",  "SEEDSIM_NGSPICE_LIB", "SEEDSIM_CACHE_DIR", "SEEDSIM_CACHE_KEY",
                                       "XDG_CONFIG_HOME", "HOME",                "TMPDIR"};

}  // namespace

std::string UserEnv(const char* name) {
  bool known = false;
  for (const char* k : kDocumented) known = known || std::strcmp(k, name) == 0;
  if (!known) throw std::logic_error(std::string("UserEnv: ") + name + " is not a documented setting");
  const char* v = std::getenv(name);
  return v ? v : "";
}

}  // namespace seedsim::base
