// seedsim::spice::NgspiceVersion — the version of the libngspice actually loaded.
#pragma once

#include <string>

namespace seedsim::spice {

// The version string libngspice reports for itself (`version -s`, e.g.
// "39.3"), asked once per process from a short-lived Engine and remembered.
// Falls back to the version seedsim was built against (seedsim/version.h,
// kNgspiceBuildVersion) if the library cannot be loaded or does not answer.
// Thread-safe.
std::string NgspiceVersion();

}  // namespace seedsim::spice
