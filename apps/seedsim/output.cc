#include "seedsim/output.h"

#include <atomic>
#include <memory>

#include "pipeline/cache_limit.h"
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

void AddCacheOptions(CLI::App* cmd, CacheArgs& a, bool with_no_cache) {
  a.dir = pipeline::DefaultCacheDir();
  cmd->add_option("--cache-dir,--cache", a.dir,
                  "cache folder for force waveforms and circuit results (default $SEEDSIM_CACHE_DIR or .seedsim-cache)")
      ->capture_default_str();
  cmd->add_option("--cache-max-mb", a.max_mb,
                  "size cap of the cache folder, MB; least recently used entries are evicted (default 4096, and "
                  "the scene's cache.max_mb for the entries its run wrote; 0 = no cap)")
      ->check(CLI::Range(0.0, 1e7));
  if (with_no_cache) cmd->add_flag("--no-cache", a.no_cache, "neither read nor write any cache (nothing left on disk)");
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
