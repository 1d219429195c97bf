// seedsim::base::UserEnv — the one place library code reads the environment.
//
// Only documented user configuration is read (README.md, "Environment"):
//   SEEDSIM_DATA_DIR     the data folder (circuit/data_dir.h)
//   SEEDSIM_NGSPICE_LIB  the libngspice shared object (spice/engine.h)
//   SEEDSIM_CACHE_DIR    the cache folder (pipeline/cache_limit.h)
//   SEEDSIM_CACHE_KEY    the cache key file (dem/cache_auth.h), else
//   XDG_CONFIG_HOME, HOME  the standard places for it
//   TMPDIR               where private temporary folders go (spice/private_folder.h)
// Anything else (debug switches, test fault injection) belongs to the program,
// which passes it in through options or the log sink (base/log.h).
//
// Thread-safety: safe as long as nothing calls setenv concurrently.
#pragma once

#include <string>

namespace seedsim::base {

// The value of environment variable `name`, "" when unset or empty. Throws
// std::logic_error for a name not in the list above (a programming error).
std::string UserEnv(const char* name);

}  // namespace seedsim::base
