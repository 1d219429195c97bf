// One simulated reading of the seed-mass monitor through the installed
// seedsim library: the calibration scene's sensors and circuit, the reduced
// force model, one κ value. Prints the reading and where the data came from.
#include <cstdio>
#include <exception>

#include <seedsim/calibration/calibrate.h>
#include <seedsim/circuit/data_dir.h>
#include <seedsim/pipeline/pipeline.h>
#include <seedsim/scene/scene.h>
#include <seedsim/version.h>

int main() {
  using namespace seedsim;
  try {
    std::printf("seedsim %s\ndata dir: %s\n", kVersion, circuit::DataDir().c_str());
    scene::Scene base = scene::LoadScene(circuit::DataPath("calibration/default.toml"));
    calibration::Reading r{};
    r.seed_type = 1;
    r.f_hz = 11;
    r.amp_mm = 4;
    r.kappa = 1.0;
    r.force_seed = 1;
    r.noise_seed = 2;
    pipeline::Pipeline::Options o;
    o.cache_dir = "";  // compute afresh, leave nothing behind
    pipeline::Pipeline pipe(o);
    const pipeline::PointResult p = pipe.Run(calibration::ReadingScene(base, r)).points.at(0);
    std::printf("reading_v: %.6f\nsettled: %d\n", p.reading_v, p.settled ? 1 : 0);
    return p.reading_v > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "seedsim_one_reading: %s\n", e.what());
    return 1;
  }
}
