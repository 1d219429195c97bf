#include "spice/ngspice_version.h"

#include <mutex>
#include <regex>

#include "seedsim/version.h"
#include "spice/engine.h"

namespace seedsim::spice {

std::string NgspiceVersion() {
  static std::once_flag once;
  static std::string version;
  std::call_once(once, [] {
    version = kNgspiceBuildVersion;
    try {
      Engine engine;
      engine.Command("version -s");
      // ngspice prints e.g. "** ngspice-39.3 : Circuit level simulation program".
      const std::regex re(R"(ngspice-([0-9]+(\.[0-9]+)*))");
      for (const std::string& line : engine.last_log()) {
        std::smatch m;
        if (std::regex_search(line, m, re)) {
          version = m[1];
          return;
        }
      }
    } catch (const std::exception&) {
      // keep the build-time version
    }
  });
  return version;
}

}  // namespace seedsim::spice
