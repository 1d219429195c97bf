// seedsim_transfer_fit: validates the reduced model's expected force at the
// nodes the shape fit marked (unvalidated_node = 1: thick beds at high Γ)
// against long full-DEM readings, and fits the model's momentum transfer
// between landings (table momentum_sd_rel) where the DEM reads above it.
// Either way it clears the node's flag.
//
//   ./build/bench/seedsim_transfer_fit --params PARAMS_WITH_MARKED_NODES
//       --out models/reduced/params.json --csv models/reduced/thick_bed_validation.csv
//       --cache build/dem_cache --patch-mm 60 --threads 2 --dem-seeds 2
//       --node-dem-seeds 2:12:5=2,3 --average-cycles 32 --agree-pct 0.5
//
// Why (models/reduced/README.md, "Thick beds at high Γ"): on the default
// 20 mm periodic patch the bed there skips part of a landing now and then
// and lands the harder a cycle later. The envelope detector holds those hard
// landings, so a 20 mm DEM bed reads 2-6 % of reading above any periodic
// force with the same mean and shape. On a 60 mm patch three of the four
// nodes land every cycle and read as the expected force does; seed type 2 at
// 12 Hz / 5 mm still skips, less. The q terms of the reduced model
// (landing k delivers J_k + q_{k-1} - q_k) are the skipping mechanism; where
// the DEM reads more than --agree-pct (% of κ, through the expected force's
// slope at the node) above the expected force, this tool sets their size so
// that the model's mean reading over --model-seeds equals the full DEM's
// over --dem-seeds, by bisection with the same draws at every step. It
// reports beside it the flight-phase per-cycle impulse spread of both (the
// force statistic the mechanism is about, not fitted), and the node's
// reading with the expected force (no transfer).
//
// Each node is read at its own training setting (f, A, κ from
// fit_points.csv), so a node's fit does not move another node's reading.
// Readings use the reading scene (--scene, default the calibration scene)
// with circuit.average_cycles = --average-cycles, bed.patch_mm = --patch-mm
// and force.threads = --threads when given. The full-DEM records are cached
// (--cache): a 64-cycle record at κ 1.8 takes 3-4 min of one core on 20 mm;
// a 32-cycle one on 60 mm about 15-35 min.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "circuit/data_dir.h"
#include "dem/reduced_model.h"
#include "pipeline/pipeline.h"
#include "scene/scene.h"

using namespace seedsim;

namespace {

struct NodeSetting {
  int seed_type;
  double f_hz, amp_mm, kappa, gamma;
};

// Training settings from fit_points.csv (seed_type, f_hz, amp_mm, sma_g_cm2, gamma columns).
std::vector<NodeSetting> ReadSettings(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> head;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) head.push_back(c);
  }
  auto col = [&](const std::string& name) {
    for (size_t i = 0; i < head.size(); ++i)
      if (head[i] == name) return i;
    throw std::runtime_error(path + ": no column " + name);
  };
  const size_t ct = col("seed_type"), cf = col("f_hz"), ca = col("amp_mm"), ck = col("sma_g_cm2"), cg = col("gamma");
  std::vector<NodeSetting> out;
  for (int lineno = 2; std::getline(in, line); ++lineno) {
    std::vector<std::string> v;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
    if (v.size() < head.size()) throw std::runtime_error(path + ":" + std::to_string(lineno) + ": too few fields");
    out.push_back({std::stoi(v[ct]), std::stod(v[cf]), std::stod(v[ca]), std::stod(v[ck]), std::stod(v[cg])});
  }
  return out;
}

// Inserts κ node `k` (g/cm²) into every table, each value interpolated
// linearly in log κ between its neighbours as ReducedParams::Shape does, so
// the shape does not change anywhere; the new column's momentum transfer and
// unvalidated flag are 0. A node that is already there is left alone.
void InsertKappaNode(dem::ReducedParams& p, double k) {
  auto& kn = p.kappa_nodes;
  for (double x : kn)
    if (std::abs(x - k) < 1e-9) return;
  if (!(k > kn.front() && k < kn.back())) throw std::runtime_error("--onset-kappa must lie between the outer kappa nodes");
  size_t j = 1;
  while (kn[j] < k) ++j;  // insert before j
  const double u = (std::log(k) - std::log(kn[j - 1])) / (std::log(kn[j]) - std::log(kn[j - 1]));
  auto widen = [&](std::vector<std::vector<double>>& t, bool zero) {
    for (auto& row : t) row.insert(row.begin() + long(j), zero ? 0.0 : (1 - u) * row[j - 1] + u * row[j]);
  };
  for (int s = 0; s < 2; ++s) {
    for (auto* t : {&p.delay_s[s], &p.width_s[s], &p.dip[s], &p.recover_s[s], &p.width_scatter[s], &p.landing_jitter_s[s]})
      widen(*t, false);
    widen(p.momentum_sd[s], true);
    if (!p.unvalidated[s].empty()) widen(p.unvalidated[s], true);
  }
  kn.insert(kn.begin() + long(j), k);
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / double(v.size());
}

}  // namespace

int Run(int argc, char** argv) {
  CLI::App app{"Fit the reduced model's momentum transfer at thick-bed nodes to full-DEM readings"};
  std::string params_path = dem::DefaultReducedParamsPath(), out_path, csv_path = "transfer_fit.csv";
  std::string points_path = circuit::DataPath("models/reduced/fit_points.csv");
  std::string scene_path = circuit::DataPath("calibration/default.toml"), cache_dir = "build/dem_cache";
  std::vector<std::uint64_t> dem_seeds = {1, 2}, model_seeds = {101, 102, 103, 104};
  int average_cycles = 64, steps = 9;
  double sd_max = 0.45, onset_kappa = 0, patch_mm = 0, agree_pct = 0;
  int threads = 0;
  std::vector<std::string> node_seed_specs;
  app.add_option("--params", params_path, "reduced-model parameters to start from");
  app.add_option("--out", out_path, "parameters written (default: --params)");
  app.add_option("--csv", csv_path, "per-node fit table");
  app.add_option("--points", points_path, "fit_points.csv of the shape fit (the nodes' training settings)");
  app.add_option("--scene", scene_path, "reading scene (sensors, circuit)");
  app.add_option("--cache", cache_dir, "force cache folder (full-DEM records)");
  app.add_option("--dem-seeds", dem_seeds, "full-DEM insertion seeds of the target readings")->delimiter(',');
  app.add_option("--model-seeds", model_seeds, "reduced-model seeds of the fitted readings")->delimiter(',');
  app.add_option("--average-cycles", average_cycles, "cycles a reading averages")->check(CLI::Range(8, 4096));
  app.add_option("--steps", steps, "bisection steps")->check(CLI::Range(1, 30));
  app.add_option("--sd-max", sd_max, "largest momentum transfer tried, of W T")->check(CLI::Range(0.01, 0.45));
  app.add_option("--onset-kappa", onset_kappa,
                 "insert a kappa node here with no transfer (shape interpolated, so unchanged): the transfer then "
                 "starts above it instead of spreading down to the next training node (0: none)");
  app.add_option("--patch-mm", patch_mm,
                 "side of the full DEM's periodic patch, mm (0: the scene's bed.patch_mm). The default 20 mm "
                 "patch skips landings at thick beds at high Gamma; 60 mm does not (models/reduced/README.md)")
      ->check(CLI::Range(0.0, 200.0));
  app.add_option("--threads", threads, "full-DEM threads, 1 or 2 (0: the scene's force.threads); results do not depend on it")
      ->check(CLI::Range(0, 2));
  app.add_option("--agree-pct", agree_pct,
                 "a node whose full-DEM reading lies at most this far above the expected force's, in % of kappa "
                 "(through the expected force's own slope dV/dkappa at the node), is validated with no transfer "
                 "(0: only a reading at or below it)")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--node-dem-seeds", node_seed_specs,
                 "TYPE:F_HZ:A_MM=S1,S2,...: the full-DEM insertion seeds at one node's training setting instead of "
                 "--dem-seeds (repeatable), e.g. more seeds where the DEM reads near --agree-pct");
  CLI11_PARSE(app, argc, argv);
  struct NodeSeeds {
    int seed_type;
    double f_hz, amp_mm;
    std::vector<std::uint64_t> seeds;
  };
  std::vector<NodeSeeds> node_seeds;
  for (const std::string& spec : node_seed_specs) {
    NodeSeeds n{};
    const size_t eq = spec.find('=');
    char colon1 = 0, colon2 = 0, rest = 0;
    std::istringstream head(spec.substr(0, eq));
    head >> n.seed_type >> colon1 >> n.f_hz >> colon2 >> n.amp_mm;
    std::stringstream seeds(eq == std::string::npos ? "" : spec.substr(eq + 1));
    for (std::string t; std::getline(seeds, t, ',');) n.seeds.push_back(std::stoull(t));
    if (!head || colon1 != ':' || colon2 != ':' || (head >> rest) || n.seeds.empty())
      throw std::runtime_error("--node-dem-seeds " + spec + ": expected TYPE:F_HZ:A_MM=S1,S2,...");
    node_seeds.push_back(n);
  }
  if (out_path.empty()) out_path = params_path;

  dem::ReducedParams params = dem::LoadReducedParams(params_path);
  if (onset_kappa > 0) InsertKappaNode(params, onset_kappa);
  const std::vector<NodeSetting> settings = ReadSettings(points_path);
  scene::Scene base = scene::LoadScene(scene_path);
  base.average_cycles = average_cycles;
  base.averaging = "fixed";
  if (patch_mm > 0) base.patch_mm = patch_mm;
  if (threads > 0) base.dem_threads = threads;
  // Every reading here averages --average-cycles: the skipping-bed rule
  // (circuit.skipping_bed_average_cycles) would lengthen the trial model's
  // readings wherever a trial transfer is non-zero, and the DEM's wherever
  // the installed table has one, so the two would not compare like with like.
  base.skipping_bed_average_cycles = 0;

  pipeline::Pipeline::Options fo;
  fo.out_dir = "";
  fo.cache_dir = cache_dir;
  fo.on_warning = [](const std::string& m) { std::fprintf(stderr, "warning: %s\n", m.c_str()); };
  pipeline::Pipeline full_pipe(fo);
  const std::string trial_path = out_path + ".trial.json";

  std::ofstream csv(csv_path);
  if (!csv) throw std::runtime_error("cannot write " + csv_path);
  csv << "seed_type,f_hz,amp_mm,sma_g_cm2,gamma,dem_seeds,dem_reading_v,dem_reading_sd_v,expected_reading_v,"
         "momentum_sd_rel,model_reading_v,dem_flight_impulse_sd_rel,model_flight_impulse_sd_rel,patch_mm,average_cycles,"
         "dem_reading_error_pct,dem_reading_error_sd_pct\n";
  for (int s = 0; s < 2; ++s) {
    if (params.unvalidated[s].empty()) continue;
    for (size_t gi = 0; gi < params.gamma_nodes.size(); ++gi)
      for (size_t ki = 0; ki < params.kappa_nodes.size(); ++ki) {
        if (params.unvalidated[s][gi][ki] != 1) continue;
        const double g = params.gamma_nodes[gi], k = params.kappa_nodes[ki];
        const NodeSetting* node = nullptr;
        for (const auto& n : settings)
          if (n.seed_type == s + 1 && std::abs(n.gamma - g) < 1e-3 && std::abs(n.kappa - k) < 1e-9) node = &n;
        if (!node) throw std::runtime_error("no training setting for a flagged node in " + points_path);
        auto reading_scene = [&](const std::string& model, std::uint64_t seed, double kappa) {
          scene::Scene sc = base;
          sc.force_model = model;
          return calibration::ReadingScene(sc, {s + 1, node->f_hz, node->amp_mm, kappa, 0, false, seed, seed + 1000003});
        };
        // Target: the full DEM's mean reading, and its flight-phase impulse spread.
        std::vector<std::uint64_t> seeds_here = dem_seeds;
        for (const NodeSeeds& n : node_seeds)
          if (n.seed_type == s + 1 && std::abs(n.f_hz - node->f_hz) < 1e-6 && std::abs(n.amp_mm - node->amp_mm) < 1e-6)
            seeds_here = n.seeds;
        std::vector<double> dem_v, dem_sd;
        for (std::uint64_t seed : seeds_here) {
          const scene::Scene sc = reading_scene("full", seed, k);
          dem_v.push_back(full_pipe.Run(sc).points.at(0).reading_v);
          dem_sd.push_back(dem::FlightPhaseCycles(full_pipe.ReadingForce(sc, k), node->f_hz).impulse_sd_w());
        }
        double var = 0;
        for (double v : dem_v) var += (v - Mean(dem_v)) * (v - Mean(dem_v));
        const double dem_v_sd = dem_v.size() > 1 ? std::sqrt(var / double(dem_v.size() - 1)) : 0.0;
        // The model's mean reading with transfer x at this node (same draws every time).
        std::vector<double> model_sd;
        auto model_reading = [&](double x, bool keep_sd, double kappa) {
          dem::ReducedParams p = params;
          p.momentum_sd[s][gi][ki] = x;
          dem::SaveReducedParams(p, trial_path);
          pipeline::Pipeline::Options mo;
          mo.out_dir = "";
          mo.cache_dir = "";
          mo.reduced_params_path = trial_path;
          mo.on_warning = [](const std::string&) {};
          pipeline::Pipeline pipe(mo);
          std::vector<double> v;
          if (keep_sd) model_sd.clear();
          for (std::uint64_t seed : model_seeds) {
            const scene::Scene sc = reading_scene("reduced", seed, kappa);
            v.push_back(pipe.Run(sc).points.at(0).reading_v);
            if (keep_sd) model_sd.push_back(dem::FlightPhaseCycles(pipe.ReadingForce(sc, kappa), node->f_hz).impulse_sd_w());
          }
          return Mean(v);
        };
        const double target = Mean(dem_v), v0 = model_reading(0.0, false, k);
        // The DEM reading's error in % of kappa, through the expected force's
        // slope at the node (its reading 10 % of kappa lower): what a
        // calibration on the expected force would make of it.
        const double v_low = model_reading(0.0, false, 0.9 * k);
        const double pct_per_v = 10.0 / (v0 - v_low);
        const double error_pct = (target - v0) * pct_per_v, error_sd_pct = dem_v_sd * pct_per_v;
        double lo = 0, hi = sd_max;
        const double vhi = model_reading(hi, false, k);
        std::printf("type %d  %.2f Hz / %.2f mm  kappa %.2f (Gamma %.3f): DEM %.5f V (sd %.5f, %zu seeds), "
                    "expected force %.5f V (DEM %+.2f %% of kappa, sd %.2f %%), transfer %.2f -> %.5f V\n",
                    s + 1, node->f_hz, node->amp_mm, k, g, target, dem_v_sd, dem_v.size(), v0, error_pct, error_sd_pct,
                    hi, vhi);
        std::fflush(stdout);
        double x;
        if (target <= v0 || error_pct <= agree_pct) {
          x = 0;
          std::printf("  validated: the DEM reads %+.2f %% of kappa from the expected force (at most %.2f %% above "
                      "it is agreement); no transfer\n", error_pct, agree_pct);
        } else if (target >= vhi) {
          x = hi;
          std::printf("  the DEM reads above the model's at the largest transfer tried; kept %.2f\n", hi);
        } else {
          for (int i = 0; i < steps; ++i) {
            const double mid = 0.5 * (lo + hi);
            (model_reading(mid, false, k) < target ? lo : hi) = mid;
          }
          x = 0.5 * (lo + hi);
        }
        const double vx = model_reading(x, true, k);
        std::printf("  momentum_sd_rel %.4f: model %.5f V; flight-phase impulse sd: DEM %.3f, model %.3f\n", x, vx,
                    Mean(dem_sd), Mean(model_sd));
        std::fflush(stdout);
        params.momentum_sd[s][gi][ki] = x;
        params.unvalidated[s][gi][ki] = 0;
        char row[512];
        std::string seeds_txt;
        for (std::uint64_t seed : seeds_here) {
          if (!seeds_txt.empty()) seeds_txt += ' ';
          seeds_txt += std::to_string(seed);
        }
        std::snprintf(row, sizeof row, "%d,%.4g,%.4g,%.4g,%.6f,%s,%.6f,%.6f,%.6f,%.5f,%.6f,%.5f,%.5f,%.4g,%d,%.3f,%.3f\n",
                      s + 1, node->f_hz, node->amp_mm, k, g, seeds_txt.c_str(), target, dem_v_sd, v0, x, vx,
                      Mean(dem_sd), Mean(model_sd), base.patch_mm, average_cycles, error_pct, error_sd_pct);
        csv << row;
        csv.flush();
      }
  }
  std::remove(trial_path.c_str());
  dem::SaveReducedParams(params, out_path);
  std::printf("wrote %s and %s\n", out_path.c_str(), csv_path.c_str());
  return 0;
}

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "seedsim_transfer_fit: error: %s\n", e.what());
    return 1;
  }
}
