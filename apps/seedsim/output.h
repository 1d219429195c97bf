// What every subcommand shares about its output: progress on standard error
// (silenced by the global --quiet flag) and the version keys of JSON outputs.
#pragma once

#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "progress/progress.h"

namespace seedsim::app {

// The global --quiet flag (set by main before any subcommand runs).
void SetQuiet(bool quiet);
bool Quiet();

// Progress for a long command: an empty callback with --quiet, else a
// progress::TextRenderer on standard error (a bar with rate and ETA on a
// terminal, a plain line every few seconds otherwise). All callbacks returned
// share one renderer. Standard output is never touched, so --json stays clean.
progress::Callback CliProgress();

// The cache options every command that caches accepts, with one spelling and
// one default: --cache-dir DIR (alias --cache; default $SEEDSIM_CACHE_DIR or
// .seedsim-cache), --cache-max-mb MB (default: kDefaultCacheMaxMb, and the
// scene's cache.max_mb for its own entries; 0 = no cap) and, where it
// applies, --no-cache (nothing read or written).
struct CacheArgs {
  std::string dir;
  bool no_cache = false;
  double max_mb = -1;  // -1: not given
  std::string Dir() const { return no_cache ? std::string() : dir; }   // "" = no cache
  std::optional<double> MaxMb() const { return max_mb >= 0 ? std::optional<double>(max_mb) : std::nullopt; }
};
void AddCacheOptions(CLI::App* cmd, CacheArgs& args, bool with_no_cache = true);

// Adds "seedsim_version" and "ngspice_version" (the libngspice loaded at run
// time) to a JSON summary.
void AddVersionKeys(nlohmann::json& j);
void AddVersionKeys(nlohmann::ordered_json& j);

}  // namespace seedsim::app
