// `seedsim budget SCENE.toml --out DIR [--jobs N] [--json]`: the uncertainty
// budget (JCGM 100) of the measured κ per operating setting and κ
// (libsim/budget/budget.h), written as a report folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include <nlohmann/json.hpp>

#include "budget/budget.h"
#include "budget/report.h"
#include "calibration/calibrate.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"

namespace seedsim::app {
namespace {

namespace fs = std::filesystem;

struct BudgetArgs {
  std::string scene_path, out_dir;
  int jobs = 0;
  bool jobs_given = false;
  CacheArgs cache;
  bool json = false;
};

void RunBudget(const BudgetArgs& a) {
  const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
  if (a.jobs_given && (a.jobs < 1 || a.jobs > 256)) throw UsageError("--jobs must be 1..256, got " + std::to_string(a.jobs));
  if (const std::string why = pipeline::OutputParentProblem(fs::path(a.out_dir).lexically_normal().parent_path().string());
      !why.empty())
    throw OutputError("--out: " + why);
  budget::BudgetPlan plan;
  try {
    plan = budget::LoadBudgetPlan(a.scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  std::unique_ptr<pipeline::OutputFolder> folder;
  try {
    folder = std::make_unique<pipeline::OutputFolder>(a.out_dir);
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());
  } catch (const fs::filesystem_error& e) {
    throw OutputError(std::string("--out: cannot write: ") + e.what());
  }
  budget::BudgetOptions o;
  o.jobs = a.jobs_given ? std::min(a.jobs, cores) : cores;
  o.cache_dir = a.cache.Dir();
  o.cache_max_mb = a.cache.MaxMb();
  o.on_progress = CliProgress();
  std::fprintf(stderr, "seedsim budget: %s, %s\n", a.scene_path.c_str(), Plural(std::size_t(o.jobs), "worker").c_str());
  budget::BudgetResult r;
  try {
    r = budget::ComputeBudget(plan, o);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  } catch (const calibration::TableError& e) {
    throw InputError(e.what());
  }
  budget::ReportOptions ro;
  ro.scene_label = a.scene_path;
  ro.command = "seedsim budget " + a.scene_path + " --out " + a.out_dir;
  budget::WriteBudgetOutputs(plan, r, folder->staging(), ro);
  folder->Commit();
  std::FILE* out = ResultStream(a.json);
  for (const std::string& mode : plan.modes) {
    const budget::SettingBudget* worst = nullptr;
    int ok = 0, n = 0;
    for (const auto& sb : r.settings)
      if (sb.mode == mode) {
        ++n;
        ok += sb.worst_U_pct <= plan.spec_pct;
        if (!worst || sb.worst_U_pct > worst->worst_U_pct) worst = &sb;
      }
    if (worst)
      std::fprintf(out,
                   "seedsim budget: %s: worst expanded uncertainty %.3g %% of kappa (seed #%d, %g Hz / %g mm, kappa %g; "
                   "dominant: %s); %d of %d settings within %.3g %%\n",
                   mode.c_str(), worst->worst_U_pct, worst->setting.seed_type, worst->setting.f_hz, worst->setting.amp_mm,
                   worst->worst_kappa, worst->dominant.c_str(), ok, n, plan.spec_pct);
  }
  std::fprintf(out, "seedsim budget: %d readings in %.1f s; report %s\n", r.readings, r.wall_s,
               (fs::path(a.out_dir) / "report.md").c_str());
  if (a.json) {
    std::ifstream in(fs::path(a.out_dir) / "summary.json");
    nlohmann::json j = nlohmann::json::parse(in);
    AddVersionKeys(j);
    std::printf("%s\n", j.dump().c_str());
  }
}

}  // namespace

void AddBudgetCommand(CLI::App& app) {
  auto args = std::make_shared<BudgetArgs>();
  CLI::App* cmd = app.add_subcommand("budget", "Uncertainty budget (JCGM 100) of the measured kappa per setting and kappa");
  cmd->add_option("scene", args->scene_path, "budget scene (TOML with a [budget] table)")->required();
  cmd->add_option("--out", args->out_dir, "report folder")->required();
  cmd->add_option("--jobs", args->jobs, "worker threads, 1..256, at most the cores (default: all cores)");
  AddCacheOptions(cmd, args->cache);
  cmd->add_flag("--json", args->json, "print summary.json on standard output");
  cmd->callback([args, cmd] {
    args->jobs_given = cmd->count("--jobs") > 0;
    RunBudget(*args);
  });
}

}  // namespace seedsim::app
