// margins: how close the sensor front-end and every stage of the chain come
// to their rails over the whole operating range.
//
//   ./build/bench/margins [--scene calibration/default.toml] [--sma 0.2,1.0,1.8,2.4] [--out margins.csv]
//
// Runs one reading (force seed 1) per seed type × f × A of the calibration
// scene's grid and per κ of --sma, and prints, per κ, the lowest and highest
// voltage each node reached (sensor outputs before the front-end's clip,
// then each stage output over the reading's block) and the margin to the
// rails: the front-end's swing limits for the sensors, 0 and 5 V (the
// op-amps swing to within 10 mV of them) for the stages. The per-reading
// figures go to --out (CSV, volts).
#include <CLI/CLI.hpp>

#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "calibration/calibrate.h"
#include "pipeline/pipeline.h"

using namespace seedsim;

int main(int argc, char** argv) {
  CLI::App app{"Margins of the sensor front-end and the chain's stages to their rails"};
  std::string scene_path = "calibration/default.toml", out_csv = "margins.csv";
  std::vector<double> kappas = {0.2, 1.0, 1.8, 2.4};
  app.add_option("--scene", scene_path, "calibration scene (grid, sensors, circuit)");
  app.add_option("--sma", kappas, "κ values, g/cm²")->delimiter(',');
  app.add_option("--out", out_csv, "per-reading CSV");
  CLI11_PARSE(app, argc, argv);

  const calibration::CalibrationPlan plan = calibration::LoadCalibrationPlan(scene_path);
  pipeline::Pipeline::Options po;
  // The pipeline's output files go to a private temporary folder (mkdtemp),
  // removed on exit: only margins.csv is this tool's output.
  struct Scratch {
    std::string p = (std::filesystem::temp_directory_path() / "seedsim-margins-XXXXXX").string();
    Scratch() {
      if (!::mkdtemp(p.data())) throw std::runtime_error("cannot make a temporary folder " + p);
    }
    ~Scratch() {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
    }
  } scratch;
  po.out_dir = scratch.p;
  po.cache_dir = "";
  std::vector<std::string> warnings;
  po.on_warning = [&](const std::string& m) { warnings.push_back(m); };
  pipeline::Pipeline pipe(po);
  const std::vector<std::string> stages = {"out_diff", "out_lpf", "out_bias", "out_env", "out"};
  struct Extremes {
    double lo = 1e300, hi = -1e300;
    std::string lo_at, hi_at;
  };
  std::map<double, std::map<std::string, Extremes>> worst;  // κ -> node -> extremes
  std::map<double, long> clipped;
  std::ofstream csv(out_csv);
  csv << "seed_type,f_hz,amp_mm,sma_g_cm2,reading_v,sensor_min_v,sensor_max_v,sensor_clipped_samples";
  for (const auto& n : stages) csv << "," << n << "_min_v," << n << "_max_v";
  csv << "\n";
  for (int type : plan.seed_types)
    for (double f : plan.freqs_hz)
      for (double a : plan.amps_mm)
        for (double k : kappas) {
          calibration::Reading r{type, f, a, k, 0, false, 1, 1};
          const pipeline::PointResult p = pipe.Run(calibration::ReadingScene(plan.base, r)).points.at(0);
          char at[64];
          std::snprintf(at, sizeof at, "#%d %g Hz %g mm", type, f, a);
          auto note = [&](const std::string& node, double lo, double hi) {
            Extremes& e = worst[k][node];
            if (lo < e.lo) e.lo = lo, e.lo_at = at;
            if (hi > e.hi) e.hi = hi, e.hi_at = at;
          };
          const pipeline::SensorMargins m = p.sensor_margins.value();  // a reading always has them
          note("sensors", m.min_v, m.max_v);
          clipped[k] += m.clipped_samples;
          csv << type << "," << f << "," << a << "," << k << "," << p.reading_v << "," << m.min_v << "," << m.max_v
              << "," << m.clipped_samples;
          for (const auto& n : stages) {
            const auto& mm = p.stage_swing_v.at(n);
            note(n, mm.first, mm.second);
            csv << "," << mm.first << "," << mm.second;
          }
          csv << "\n";
          std::fprintf(stderr, "margins: %s κ %.2f done\n", at, k);
        }
  const double rail_lo = plan.base.rail_low_v, rail_hi = plan.base.rail_high_v;
  std::printf("| κ (g/cm²) | node | lowest (V) | highest (V) | margin low (V) | margin high (V) | sensor samples clipped |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|\n");
  for (const auto& [k, nodes] : worst) {
    for (const std::string n : {"sensors", "out_diff", "out_lpf", "out_bias", "out_env", "out"}) {
      const Extremes& e = nodes.at(n);
      const double lo_rail = n == "sensors" ? rail_lo : 0.0, hi_rail = n == "sensors" ? rail_hi : 5.0;
      std::printf("| %.1f | %s | %.3f (%s) | %.3f (%s) | %.3f | %.3f | %s |\n", k, n.c_str(), e.lo, e.lo_at.c_str(), e.hi,
                  e.hi_at.c_str(), e.lo - lo_rail, hi_rail - e.hi, n == "sensors" ? std::to_string(clipped[k]).c_str() : "");
    }
  }
  std::printf("\n%zu warnings (front-end clipping or unsettled readings)\n", warnings.size());
  return 0;
}
