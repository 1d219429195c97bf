// `seedsim merge DIR... --scene SCENE.toml --out DIR`: order-independent merge
// of Monte Carlo run directories (shards of a job array, MPI ranks) into one
// result. The inputs are untrusted: read-only, checked against the plan of
// the scene the user names (never a path stored in a shard).
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "montecarlo/runner.h"
#include "montecarlo/tolerance.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"

namespace seedsim::app {

namespace mc = seedsim::montecarlo;
// In cmd_montecarlo.cc.
nlohmann::json ExportMonteCarloResults(const mc::MonteCarloPlan& plan, const std::string& dir, std::uint64_t seed,
                                       std::uint64_t samples, double wall_s);
mc::MonteCarloPlan LoadMonteCarloScene(const std::string& path);

namespace {

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string scene_path;
  std::string out_dir;
  bool json = false;
};

void RunMerge(const MergeArgs& a) {
  const mc::MonteCarloPlan plan = LoadMonteCarloScene(a.scene_path);
  std::map<std::string, std::string> meta;
  try {
    meta = mc::MergeRuns(plan, a.scene_path, a.dirs, a.out_dir);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  } catch (const std::runtime_error& e) {  // StoreError (file named), filesystem errors
    throw InputError(e.what());
  }
  const nlohmann::json j = ExportMonteCarloResults(plan, a.out_dir, std::stoull(meta.at("seed")), std::stoull(meta.at("samples")), 0.0);
  std::fprintf(stderr, "seedsim merge: %s -> %s (%s)\n", Plural(a.dirs.size(), "input").c_str(), a.out_dir.c_str(),
               Plural(j.at("samples").get<std::uint64_t>(), "sample").c_str());
  if (a.json) std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void AddMergeCommand(CLI::App& app) {
  auto m = std::make_shared<MergeArgs>();
  CLI::App* mg = app.add_subcommand("merge", "merge Monte Carlo run directories (shards) into one result");
  mg->add_option("dirs", m->dirs, "run directories")->required();
  mg->add_option("--scene", m->scene_path, "the Monte Carlo scene of the run (its hash must match the inputs')")->required();
  mg->add_option("--out", m->out_dir, "output directory")->required();
  mg->add_flag("--json", m->json, "print summary.json on standard output");
  mg->callback([m] { RunMerge(*m); });
}

}  // namespace seedsim::app
