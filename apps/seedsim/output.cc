#include "seedsim/output.h"

#include <atomic>
#include <memory>

#include "seedsim/version.h"
#include "spice/ngspice_version.h"

namespace seedsim::app {

namespace {
std::atomic<bool> g_quiet{false};
}

void SetQuiet(bool quiet) { g_quiet = quiet; }
bool Quiet() { return g_quiet; }

progress::Callback CliProgress() {
  if (Quiet()) return {};
  static const std::shared_ptr<progress::TextRenderer> renderer = std::make_shared<progress::TextRenderer>();
  return progress::TextRenderer::AsCallback(renderer);
}

void AddVersionKeys(nlohmann::json& j) {
  j["seedsim_version"] = kVersion;
  j["ngspice_version"] = spice::NgspiceVersion();
}
void AddVersionKeys(nlohmann::ordered_json& j) {
  j["seedsim_version"] = kVersion;
  j["ngspice_version"] = spice::NgspiceVersion();
}

}  // namespace seedsim::app
