// `seedsim cache info [--cache-dir DIR] [--json]` and
// `seedsim cache clear [--cache-dir DIR] [--json]`: the size of the cache
// folder, and emptying it (only the caches' own files are removed).
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "pipeline/cache_limit.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"

namespace seedsim::app {
namespace {

struct CacheCmdArgs {
  CacheArgs cache;
  bool json = false;
};

double Mb(std::uint64_t bytes) { return double(bytes) / 1e6; }

void Info(const CacheCmdArgs& a) {
  const pipeline::CacheUsage u = pipeline::ScanCache(a.cache.dir);
  // The cap in force: the one given here, else the one the last run used
  // (recorded in the folder), else the default.
  double cap = pipeline::kDefaultCacheMaxMb;
  std::string source = "default";
  if (a.cache.max_mb >= 0) {
    cap = a.cache.max_mb;
    source = "--cache-max-mb";
  } else if (const auto rec = pipeline::ReadCapInForce(a.cache.dir)) {
    cap = rec->max_mb;
    source = "last run's " + rec->source;
  }
  std::FILE* result = ResultStream(a.json);  // the result: stdout (stderr with --json)
  std::fprintf(result, "seedsim cache: %s: %zu entries, %.1f MB (cap %g MB%s, %s)\n", a.cache.dir.c_str(), u.entries,
               Mb(u.bytes), cap, cap == 0 ? ": none" : "", source.c_str());
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [name, st] : u.stages) {
    std::fprintf(result, "  %-10s %6zu entries %10.1f MB\n", name.c_str(), st.entries, Mb(st.bytes));
    stages[name] = {{"entries", st.entries}, {"size_mb", Mb(st.bytes)}};
  }
  if (a.json) {
    nlohmann::json j = {{"cache_dir", a.cache.dir},   {"exists", std::filesystem::exists(a.cache.dir)},
                        {"entries", u.entries},       {"size_mb", Mb(u.bytes)},
                        {"max_mb", cap},              {"max_mb_source", source},
                        {"stages", stages},
                        {"temporary_files", u.temporary_files}};
    AddVersionKeys(j);
    std::printf("%s\n", j.dump().c_str());
  }
}

void Clear(const CacheCmdArgs& a) {
  const pipeline::Eviction e = pipeline::ClearCache(a.cache.dir);
  std::fprintf(ResultStream(a.json), "seedsim cache: removed %zu entries (%.1f MB) from %s\n", e.entries, Mb(e.bytes),
               a.cache.dir.c_str());
  if (a.json) {
    nlohmann::json j = {{"cache_dir", a.cache.dir}, {"removed_entries", e.entries}, {"removed_mb", Mb(e.bytes)}};
    AddVersionKeys(j);
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void AddCacheCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("cache", "Size of the cache folder (info) or empty it (clear)");
  cmd->require_subcommand(1);
  auto info = std::make_shared<CacheCmdArgs>();
  CLI::App* i = cmd->add_subcommand("info", "Entries and size of the cache folder, per stage");
  AddCacheOptions(i, info->cache, false);
  i->add_flag("--json", info->json, "print one JSON object on standard output");
  i->callback([info] { Info(*info); });
  auto clear = std::make_shared<CacheCmdArgs>();
  CLI::App* c = cmd->add_subcommand("clear", "Remove every cache entry (only the caches' own files)");
  AddCacheOptions(c, clear->cache, false);
  c->add_flag("--json", clear->json, "print one JSON object on standard output");
  c->callback([clear] { Clear(*clear); });
}

}  // namespace seedsim::app
