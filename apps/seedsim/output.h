// What every subcommand shares about its output: progress on standard error
// (silenced by the global --quiet flag) and the version keys of JSON outputs.
#pragma once

#include <cstdio>
#include <optional>
#include <string>
#include <vector>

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
  // The cache folder in force ("" = no cache). Throws OutputError (exit 3) when
  // it cannot be a cache: exists and is not a folder, or cannot be created or written.
  std::string Dir() const;
  std::optional<double> MaxMb() const { return max_mb >= 0 ? std::optional<double>(max_mb) : std::nullopt; }
};
// default_dir: where a command without --cache-dir puts its cache when that
// is not the shared default (montecarlo: "OUT/cache"); args.dir stays "" then.
void AddCacheOptions(CLI::App* cmd, CacheArgs& args, bool with_no_cache = true, const char* default_dir = nullptr);

// Where a human-readable result (a reading, kappa-hat, a table, a final
// summary) goes: standard output, or standard error with --json (standard
// output then carries only the JSON object). Diagnostics always go to stderr.
inline std::FILE* ResultStream(bool json) { return json ? stderr : stdout; }

// "1 worker", "2 workers" (many: the plural when not one + "s").
std::string Plural(std::size_t n, const std::string& one, const std::string& many = "");

// --- Errors (main.cc prints every error through these) ---------------------
// The command a parse stopped in: "seedsim", "seedsim run", "seedsim cache info".
std::string CommandPath(const CLI::App& app);
// The deepest subcommand selected on the command line (app itself if none).
const CLI::App& SelectedCommand(const CLI::App& app);
// One error line on stderr: "<command>: error: <message>", and with hint
// " (see '<command> --help')".
void PrintError(const std::string& command, const std::string& message, bool hint);
// Optimal-string-alignment (Damerau-Levenshtein) distance of a and b.
std::size_t EditDistance(const std::string& a, const std::string& b);
// The candidates closest to typed: at edit distance <= 2 (and less than the
// candidate's length), or starting with typed (2 characters or more); only
// those at the smallest distance. Empty if none.
std::vector<std::string> DidYouMean(const std::string& typed, const std::vector<std::string>& candidates);
// "; did you mean 'a'?" or "; did you mean 'a' or 'b'?", "" for none.
std::string DidYouMeanText(const std::vector<std::string>& suggestions);
// The error message for a CLI11 parse error in app (after a failed app.parse):
// an unknown command or option (with did-you-mean) when the command line held
// one, else CLI11's own message.
std::string ParseErrorMessage(const CLI::App& app, const CLI::ParseError& e);

// Adds "seedsim_version", "git_commit" (seedsim::GitCommit()) and
// "ngspice_version" (the libngspice loaded at run time) to a JSON summary.
void AddVersionKeys(nlohmann::json& j);
void AddVersionKeys(nlohmann::ordered_json& j);

}  // namespace seedsim::app
