// Time of --method surrogate's draws (libsim/montecarlo/surrogate_method.h) at
// the size of a real scene: the scene's inputs and validation points, a
// design of `--design` records whose per-point errors are a smooth function of
// the inputs (the fit, not the simulator, is what is timed here), then
// `--draws` instruments on the surrogates with `--threads` threads.
//   surrogate_bench scenes/montecarlo.toml --draws 1000000 --threads 2
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "montecarlo/sample.h"
#include "montecarlo/surrogate_method.h"
#include "montecarlo/tolerance.h"

namespace mc = seedsim::montecarlo;

int main(int argc, char** argv) {
  CLI::App app("surrogate draw benchmark");
  std::string scene;
  std::uint64_t draws = 1'000'000, design = 200;
  int threads = 1;
  app.add_option("scene", scene, "Monte Carlo scene")->required();
  app.add_option("--draws", draws, "surrogate draws (default 1000000)");
  app.add_option("--design", design, "design samples (default 200)");
  app.add_option("--threads", threads, "draw threads (default 1)");
  CLI11_PARSE(app, argc, argv);
  const mc::MonteCarloPlan plan = mc::LoadMonteCarloPlan(scene);
  const std::size_t nv = mc::ValidationPointIndices(plan).size();
  std::vector<mc::SampleRecord> records;
  for (std::uint64_t i = 0; i < design; ++i) {
    mc::SampleRecord r;
    r.index = std::int64_t(i);
    r.values = mc::DrawSample(plan, 1, i, design);
    for (std::size_t v = 0; v < nv; ++v) {
      double y = 0.1 * double(v);
      for (std::size_t j = 0; j < r.values.size(); ++j) {
        const double u = plan.tolerances[j].StandardUncertaintySi(plan.lots);
        const double z = u > 0 ? (r.values[j] - plan.tolerances[j].nominal) / u : 0.0;
        y += std::sin(double(j + v)) * z + 0.05 * z * z;
      }
      r.err_nominal_pct.push_back(y);
      r.err_factory_pct.push_back(0.3 * y);
    }
    r.worst_nominal_pct = r.worst_factory_pct = 0;
    for (std::size_t v = 0; v < nv; ++v) {
      r.worst_nominal_pct = std::max(r.worst_nominal_pct, std::fabs(r.err_nominal_pct[v]));
      r.worst_factory_pct = std::max(r.worst_factory_pct, std::fabs(r.err_factory_pct[v]));
    }
    records.push_back(r);
  }
  mc::SurrogateMethodOptions o;
  o.draws = draws;
  o.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  const mc::SurrogateStudy st = mc::BuildSurrogateStudy(plan, 1, records, o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!st.available) {
    std::fprintf(stderr, "no surrogate: %s\n", st.why.c_str());
    return 1;
  }
  std::size_t terms = 0;
  for (const auto& m : st.modes)
    for (const auto& s : m.points) terms += s.terms.size();
  std::printf("%zu inputs, %zu validation points x %zu modes, %zu terms in all, design %llu: %llu draws in %.2f s "
              "(fit + draws %.2f s, %d threads), %.0f draws/s\n",
              plan.tolerances.size(), nv, st.modes.size(), terms, static_cast<unsigned long long>(design),
              static_cast<unsigned long long>(draws), st.draw_wall_s, wall, threads, double(draws) / st.draw_wall_s);
  return 0;
}
