// `seedsim run SCENE.toml [--out DIR] [--cache-dir DIR] [--cache-max-mb MB] [--no-cache] [--json]`: runs one scene
// through the pipeline (only the stages its outputs need; cached results reused).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "pipeline/pipeline.h"
#include "scene/scene.h"
#include "seedsim/commands.h"
#include "seedsim/exit_codes.h"
#include "seedsim/output.h"

namespace seedsim::app {
namespace {

struct RunArgs {
  std::string scene_path;
  std::string out_dir = "reports/run";
  CacheArgs cache;
  bool json = false;
};

nlohmann::json Summary(const scene::Scene& s, const pipeline::RunResult& r) {
  nlohmann::json run = nlohmann::json::array(), reused = nlohmann::json::array(), skipped = nlohmann::json::array();
  nlohmann::json points = nlohmann::json::array(), readings = nlohmann::json::array();
  const bool many = r.points.size() > 1;
  for (const auto& p : r.points) {
    nlohmann::json stages = nlohmann::json::object();
    for (const auto& st : p.stages) {
      const std::string name = many ? st.stage + "[sma=" + nlohmann::json(p.sma_g_cm2).dump() + "]" : st.stage;
      (st.status == pipeline::StageStatus::kComputed ? run
       : st.status == pipeline::StageStatus::kReused ? reused
                                                     : skipped)
          .push_back(name);
      stages[st.stage] = {{"status", pipeline::StageStatusName(st.status)}, {"wall_s", st.wall_s}};
    }
    nlohmann::json pj = {{"sma_g_cm2", p.sma_g_cm2}, {"weight_n", p.weight_n}, {"sma_bed_g_cm2", p.sma_bed_g_cm2}, {"mean_force_n", p.mean_force_n},
                         {"seed_count", p.seed_count}, {"stages", stages}, {"files", p.files},
                         {"in_validated_range", p.in_validated_range}};
    if (!p.range_note.empty()) pj["range_note"] = p.range_note;
    if (const auto& m = p.sensor_margins) {
      pj["sensor_min_v"] = m->min_v;
      pj["sensor_max_v"] = m->max_v;
      pj["sensor_margin_low_v"] = m->margin_low_v;
      pj["sensor_margin_high_v"] = m->margin_high_v;
      pj["sensor_clipped_samples"] = m->clipped_samples;
    }
    if (!p.warnings.empty()) pj["warnings"] = p.warnings;
    if (p.scatter_cycles > 0) {
      pj["scatter"] = {{"cycles_used", p.scatter_cycles},
                       {"cycle_scatter_rel", p.cycle_scatter_rel},
                       {"lag1_correlation", p.scatter_lag1},
                       {"reading_scatter_rel", p.reading_scatter_rel},
                       {"average_cycles_for_budget", p.average_cycles_for_budget},
                       {"average_s_for_budget", p.average_s_for_budget},
                       {"averaging", p.averaging},
                       {"average_cycles", p.average_cycles},
                       {"average_s", p.average_s},
                       {"scatter_budget_rel", p.scatter_budget_rel},
                       {"budget_met", p.budget_met}};
    }
    if (p.has_reading) {
      pj["averaging"] = p.averaging;
      pj["average_cycles"] = p.average_cycles;
      pj["average_s"] = p.average_s;
    }
    if (!p.stage_swing_v.empty()) {
      nlohmann::json sw = nlohmann::json::object();
      for (const auto& [node, mm] : p.stage_swing_v) sw[node] = {{"min_v", mm.first}, {"max_v", mm.second}};
      pj["stage_swing_v"] = sw;
    }
    if (p.has_reading) {
      pj["time_points"] = p.time_points;
      pj["reading_path"] = p.reading_path;
      if (!p.reading_path_note.empty()) pj["reading_path_note"] = p.reading_path_note;
      if (p.reading_path == "split") {
        pj["ac_points"] = p.ac_points;
        pj["guard_margin_v"] = p.guard_margin_v;
      }
      pj["reading_v"] = p.reading_v;
      pj["settled"] = p.settled;
      pj["cycles_simulated"] = p.cycles_simulated;
      readings.push_back(p.reading_v);
    }
    if (const auto& sp = p.spectra) {
      pj["psi_deg"] = sp->psi_deg;
      pj["residual_inertia_v"] = sp->residual_inertia_v;
      pj["seed_signal_v"] = sp->seed_signal_v;
      pj["residual_inertia_rel"] = sp->residual_inertia_rel;
    }
    points.push_back(pj);
  }
  nlohmann::json j = {{"scene", s.name},          {"scene_file", s.path},     {"stages_run", run},
                      {"stages_reused", reused},  {"stages_skipped", skipped}, {"wall_s", r.wall_s},
                      {"stage_wall_s", r.stage_wall_s}, {"points", points}};
  if (!readings.empty()) j["reading_v"] = many ? readings : readings[0];
  AddVersionKeys(j);
  return j;
}

void RunScene(const RunArgs& a) {
  scene::Scene s;
  try {
    s = scene::LoadScene(a.scene_path);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  if (const std::string why = pipeline::OutputParentProblem(a.out_dir); !why.empty())
    throw OutputError("--out: " + why);
  const std::string final_dir = (std::filesystem::path(a.out_dir) / s.name).string();
  std::unique_ptr<pipeline::OutputFolder> folder;
  try {
    folder = std::make_unique<pipeline::OutputFolder>(final_dir);
  } catch (const pipeline::OutputRefused& e) {
    throw OutputError(e.what());  // exit 3: a folder seedsim did not write is never replaced
  } catch (const std::filesystem::filesystem_error& e) {
    throw OutputError(std::string("--out: cannot write: ") + e.what());
  }
  pipeline::Pipeline::Options o;
  o.out_dir = a.out_dir;
  o.cache_dir = a.cache.Dir();
  o.cache_max_mb = a.cache.MaxMb();
  o.on_progress = CliProgress();
  pipeline::RunResult r;
  try {
    pipeline::Pipeline pipe(o);
    pipe.WriteInto(folder->staging());
    r = pipe.Run(s);
  } catch (const scene::SceneError& e) {
    throw InputError(e.what());
  }
  nlohmann::json j = Summary(s, r);
  // The whole folder appears at once: the summary is written last, then the
  // staging folder replaces the old one.
  const std::string summary_path = (std::filesystem::path(final_dir) / "summary.json").string();
  pipeline::WriteFileAtomically((std::filesystem::path(folder->staging()) / "summary.json").string(), j.dump(2) + "\n");
  folder->Commit();
  std::fprintf(stderr, "seedsim run: %s done in %.3f s; summary in %s\n", s.name.c_str(), r.wall_s, summary_path.c_str());
  // The result: one line per point (stdout; stderr with --json).
  for (const auto& p : r.points) {
    std::fprintf(ResultStream(a.json), "%s: sma %g g/cm2 (bed %.4f g/cm2, %d seeds): mean force %.6g N (weight %.6g N)",
                 s.name.c_str(), p.sma_g_cm2, p.sma_bed_g_cm2, int(p.seed_count), p.mean_force_n, p.weight_n);
    if (p.has_reading)
      std::fprintf(ResultStream(a.json), "; reading %.6f V (%s, %s path)", p.reading_v, p.settled ? "settled" : "NOT settled",
                   p.reading_path.c_str());
    std::fprintf(ResultStream(a.json), "\n");
  }
  if (a.json) std::printf("%s\n", j.dump().c_str());
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Run one scene (a TOML job file) through the pipeline");
  cmd->add_option("scene", args->scene_path, "scene file (TOML)")->required();
  cmd->add_option("--out", args->out_dir, "output folder; files go to DIR/<scene name>/")->capture_default_str();
  AddCacheOptions(cmd, args->cache);
  cmd->add_flag("--json", args->json, "print one JSON summary on standard output");
  cmd->callback([args] { RunScene(*args); });
}

}  // namespace seedsim::app
