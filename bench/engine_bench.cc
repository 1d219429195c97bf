// engine_bench: cost and accuracy of feeding long sampled waveforms to the
// chain in libngspice, side by side in one process.
//
//   (a) EXTERNAL sources + the engine's curvature step limiter (the default path)
//   (b) EXTERNAL sources at a fixed small step (limiter off, tmax = sample spacing)
//   (c) inline PWL sources (a shorter waveform: PWL cost grows with N^2)
//
// Each row reports wall time (median of repeats) and the DC error of the chain
// reading against a tight-tolerance reference run. Then the RSS growth over
// 1,000 repeated alter+run cycles in one engine.
//
// Usage: engine_bench [--quick] [--repeats N] [--runs-for-rss N]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "circuit/chain.h"
#include "circuit/data_dir.h"
#include "circuit/test_signals.h"

using seedsim::circuit::Chain;
using seedsim::spice::Waveform;

namespace {

struct SensorPair {
  Waveform s1, s2;
};

// 2 s of impulsive force at 11 Hz, 1e5 samples, through two sensors.
SensorPair MakeInputs(double duration_s, double sample_hz) {
  seedsim::circuit::ImpulseTrainOptions o;
  o.weight_n = 1.0;
  o.freq_hz = 11.0;
  o.duration_s = duration_s;
  o.sample_hz = sample_hz;
  o.scatter_rel = 0.2;
  o.seed = 7;
  Waveform f = seedsim::circuit::ImpulseTrainForce(o);
  SensorPair p{f, f};
  const double omega = 2 * std::numbers::pi * o.freq_hz;
  const double inertia_n = 0.1 * 4e-3 * omega * omega;
  for (std::size_t i = 0; i < f.values.size(); ++i) {
    const double t = double(i) * f.dt_s;
    const double inertia = inertia_n * std::sin(omega * t + 0.6);
    p.s1.values[i] = 0.02 * (inertia + f.values[i]);
    p.s2.values[i] = 0.02 * inertia;
  }
  return p;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

long RssKb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  return -1;
}

struct Row {
  std::string method;
  double sim_s;
  std::size_t samples;
  double wall_s;
  long points;
  double reading_v;
  double dc_error_v;
};

// PWL netlist: the bench with its EXTERNAL sources replaced by inline PWL.
std::vector<std::string> PwlBench(const SensorPair& in, const Chain::Options& o) {
  std::ifstream file(seedsim::circuit::DataPath(o.bench_netlist));
  std::vector<std::string> lines;
  std::string line;
  const std::string folder = seedsim::circuit::DataPath("netlists") + "/";
  auto lower = [](std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
  };
  while (std::getline(file, line)) {
    std::string l = lower(line);
    std::istringstream tok(l);
    std::string name, np, nm;
    tok >> name >> np >> nm;
    if (name == ".include" || name == ".lib" || name == ".inc") {
      std::string path = line.substr(line.find_first_of(" \t") + 1);
      path.erase(0, path.find_first_not_of(" \t"));
      if (!path.empty() && path[0] != '/') line = ".include " + folder + path;
    }
    if (name == o.sensor1_source || name == o.sensor2_source) {
      const Waveform& w = name == o.sensor1_source ? in.s1 : in.s2;
      lines.push_back(name + " " + np + " " + nm + " pwl(");
      char buf[64];
      std::string cont = "+";
      for (std::size_t i = 0; i < w.values.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.9g %.9g", w.t0_s + double(i) * w.dt_s, w.values[i]);
        if (cont.size() + std::strlen(buf) > 900) {
          lines.push_back(cont);
          cont = "+";
        }
        cont += buf;
      }
      lines.push_back(cont + " )");
      continue;
    }
    lines.push_back(line);
  }
  char opt[64];
  std::snprintf(opt, sizeof opt, ".options reltol=%.6g", o.reltol);
  lines.insert(lines.end() - 1, opt);
  return lines;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  int repeats = 5, rss_runs = 1000;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) quick = true, repeats = 1, rss_runs = 100;
    else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--runs-for-rss") && i + 1 < argc) rss_runs = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: engine_bench [--quick] [--repeats N] [--runs-for-rss N]\n");
      return 2;
    }
  }
  const double duration = 2.0, sample_hz = 50'000.0;  // 1e5 samples
  const double average_s = 1.0;                        // 11 whole cycles at 11 Hz
  SensorPair in = MakeInputs(duration, sample_hz);
  std::vector<Row> rows;

  // Reference: very tight simulator and limiter tolerances.
  Chain::Options ref_opt;
  ref_opt.reltol = 1e-7;
  ref_opt.external_step_rel_tol = 2e-7;
  ref_opt.max_step_s = 20e-6;
  std::fprintf(stderr, "engine_bench: reference run...\n");
  Chain ref(ref_opt);
  Chain::Result rr = ref.Run(in.s1, in.s2, duration, average_s);
  rows.push_back({"reference (limiter tol 2e-7, reltol 1e-7, tmax 20 us)", duration, in.s1.values.size(),
                  rr.wall_s, rr.time_points, rr.reading_v, 0.0});

  auto bench = [&](const std::string& label, Chain::Options opt, int reps) {
    Chain chain(opt);
    std::vector<double> walls;
    Chain::Result r;
    for (int k = 0; k < reps; ++k) {
      r = chain.Run(in.s1, in.s2, duration, average_s);
      walls.push_back(r.wall_s);
    }
    rows.push_back({label, duration, in.s1.values.size(), Median(walls), r.time_points, r.reading_v,
                    std::fabs(r.reading_v - rr.reading_v)});
  };
  std::fprintf(stderr, "engine_bench: (a) EXTERNAL + step limiter...\n");
  bench("(a) EXTERNAL + step limiter (default)", Chain::Options{}, repeats);
  std::fprintf(stderr, "engine_bench: (b) EXTERNAL, fixed 20 us step...\n");
  {
    Chain::Options fixed;
    fixed.external_step_rel_tol = 0.0;
    fixed.max_step_s = 20e-6;
    bench("(b) EXTERNAL, fixed step 20 us (limiter off)", fixed, quick ? 1 : 3);
  }
  // (c) PWL on a shorter waveform (its parse+run cost grows with N^2).
  for (double pwl_s : quick ? std::vector<double>{0.1} : std::vector<double>{0.1, 0.2}) {
    std::fprintf(stderr, "engine_bench: (c) inline PWL, %.1f s...\n", pwl_s);
    SensorPair shortin = MakeInputs(pwl_s, sample_hz);
    Chain::Options o;
    seedsim::spice::Engine engine;
    const auto t0 = std::chrono::steady_clock::now();
    engine.LoadCircuit(PwlBench(shortin, o));
    seedsim::spice::TranSpec spec;
    spec.tstop_s = pwl_s;
    spec.tstep_s = 1e-4;
    spec.tmax_s = o.max_step_s;
    auto res = engine.Tran(spec, {o.output_vector});
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // Same-length EXTERNAL run for its DC error reference.
    Chain ext_ref(ref_opt);
    const double avg = std::max(1.0, std::floor(pwl_s * 0.5 * 11.0)) / 11.0;  // whole cycles, at least one
    Chain::Result rs = ext_ref.Run(shortin.s1, shortin.s2, pwl_s, avg);
    const double reading = seedsim::spice::TimeAverage(res.at("time").real, res.at(o.output_vector).real,
                                                       pwl_s - avg, pwl_s);
    char label[96];
    std::snprintf(label, sizeof label, "(c) inline PWL, %.1f s only (parse + run)", pwl_s);
    rows.push_back({label, pwl_s, shortin.s1.values.size(), wall, long(res.at("time").size()), reading,
                    std::fabs(reading - rs.reading_v)});
  }

  std::printf("| method | simulated (s) | samples | wall (s) | time points | reading (V) | DC error (V) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows)
    std::printf("| %s | %.1f | %zu | %.4f | %ld | %.7f | %.2e |\n", r.method.c_str(), r.sim_s, r.samples,
                r.wall_s, r.points, r.reading_v, r.dc_error_v);
  const double a_wall = rows[1].wall_s;
  std::printf("\nSpeed ratios (same process): fixed-step / limiter = %.1fx, reference / limiter = %.1fx\n",
              rows[2].wall_s / a_wall, rows[0].wall_s / a_wall);

  // RSS growth over repeated runs in one engine (alter + run + destroy).
  {
    std::fprintf(stderr, "engine_bench: RSS over %d runs...\n", rss_runs);
    SensorPair shortin = MakeInputs(0.1, sample_hz);
    Chain chain;
    for (int k = 0; k < 10; ++k) chain.Run(shortin.s1, shortin.s2, 0.1, 1.0 / 11.0);
    const long before = RssKb();
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < rss_runs; ++k) chain.Run(shortin.s1, shortin.s2, 0.1, 1.0 / 11.0);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const long after = RssKb();
    std::printf("\nRSS growth over %d runs of a 0.1 s chain transient: %.2f MB (%.1f MB -> %.1f MB), %.2f ms per run\n",
                rss_runs, (after - before) / 1024.0, before / 1024.0, after / 1024.0, 1e3 * wall / rss_runs);
  }
  return 0;
}
