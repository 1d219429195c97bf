// Scene parsing: defaults, values, and each kind of bad scene with its message.
#include "scene/scene.h"

#include <unistd.h>

#include <gtest/gtest.h>

#include "testing/private_temp.h"

#include <filesystem>
#include <cstdlib>
#include <fstream>

namespace seedsim::scene {
namespace {

std::string Write(const std::string& name, const std::string& text) {
  // One folder per process: ctest runs the cases of this file as parallel
  // processes, and they all write bad.toml.
  const auto dir = seedsim::testutil::PrivateTemp();
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

// Expects LoadScene to fail with a message containing every fragment.
void ExpectError(const std::string& text, int line, const std::string& key,
                 const std::vector<std::string>& fragments) {
  const std::string path = Write("bad.toml", text);
  try {
    LoadScene(path);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const SceneError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path + ":" + std::to_string(line)), std::string::npos) << msg;
    for (const auto& f : fragments) EXPECT_NE(msg.find(f), std::string::npos) << "missing '" << f << "' in: " << msg;
  }
}

TEST(Scene, DefaultsAndValues) {
  Scene s = LoadScene(Write("ok.toml", R"TOML(
[scene]
name = "demo"
[vibration]
freq_hz = 13
amp_mm = 5.0
direction = [0, 0.6, 0.8]
[bed]
sma_g_cm2 = [0.2, 1.0, 1.8]
[sensors.mismatch]
sensitivity_rel = 0.01
[circuit.params]
"r.xchain.xdiff.r1" = 10.1e3
[outputs]
node_waveforms = ["v(out)"]
)TOML"));
  EXPECT_EQ(s.name, "demo");
  EXPECT_EQ(s.freq_hz, 13.0);
  EXPECT_EQ(s.amp_mm, 5.0);
  EXPECT_NEAR(s.direction[1], 0.6, 1e-15);
  EXPECT_EQ(s.sma_g_cm2, (std::vector<double>{0.2, 1.0, 1.8}));
  EXPECT_EQ(s.mismatch_sensitivity_rel, 0.01);
  EXPECT_EQ(s.params.at("r.xchain.xdiff.r1"), 10.1e3);
  EXPECT_EQ(s.node_waveforms, (std::vector<std::string>{"v(out)"}));
  EXPECT_EQ(s.force_model, "reduced");  // default
  EXPECT_EQ(s.seed_type, 1);
  Scene single = LoadScene(Write("one.toml", "[bed]\nsma_g_cm2 = 0.6\n"));
  EXPECT_EQ(single.sma_g_cm2, (std::vector<double>{0.6}));
}

TEST(Scene, UnknownKeyNamesAllowedKeys) {
  ExpectError("[vibration]\nfreq_hz = 11\nfrequency = 12\n", 3, "vibration.frequency",
              {"unknown key", "freq_hz", "amp_mm", "direction"});
  ExpectError("[vibrations]\nfreq_hz = 11\n", 1, "vibrations", {"unknown key", "vibration", "bed"});
}

TEST(Scene, WrongType) {
  ExpectError("[vibration]\nfreq_hz = \"eleven\"\n", 2, "vibration.freq_hz", {"wrong type string", "Hz"});
  ExpectError("[circuit]\nwarm_start = 1\n", 2, "circuit.warm_start", {"wrong type integer", "boolean"});
}

TEST(Scene, OutOfRange) {
  ExpectError("[vibration]\namp_mm = 40\n", 2, "vibration.amp_mm", {"out of range [0, 10]", "mm"});
  ExpectError("[bed]\nsma_g_cm2 = [0.2,\n 9.0]\n", 3, "bed.sma_g_cm2", {"out of range [0, 3]"});
  ExpectError("[seed]\ntype = 3\n", 2, "seed.type", {"out of range [1, 2]"});
  ExpectError("[circuit]\nreltol = 1e-4\ntemperature_c = 150\n", 3, "circuit.temperature_c",
              {"out of range [-40, 125]", "°C"});
  ExpectError("[circuit]\ntemperature_c = \"hot\"\n", 2, "circuit.temperature_c", {"wrong type string"});
  EXPECT_EQ(LoadScene(Write("t.toml", "[circuit]\ntemperature_c = -20\n")).temperature_c, -20.0);
}

TEST(Scene, AveragingKeys) {
  const Scene d = LoadScene(Write("avg_default.toml", "[bed]\nsma_g_cm2 = 0.6\n"));
  EXPECT_EQ(d.averaging, "fixed");  // committed calibration tables stay valid
  EXPECT_EQ(d.max_average_cycles, 256);
  EXPECT_EQ(d.scatter_pilot_cycles, 128);
  const Scene s = LoadScene(Write("avg.toml", "[circuit]\naveraging = \"auto\"\nmax_average_cycles = 32\n"
                                              "scatter_pilot_cycles = 64\n"));
  EXPECT_EQ(s.averaging, "auto");
  EXPECT_EQ(s.max_average_cycles, 32);
  EXPECT_EQ(s.scatter_pilot_cycles, 64);
  ExpectError("[circuit]\naverage_cycles = 8\naveraging = \"sometimes\"\n", 3, "circuit.averaging",
              {"\"sometimes\" not allowed", "\"fixed\"", "\"auto\""});
  ExpectError("[circuit]\naverage_cycles = 8\nmax_average_cycles = 6\n", 3, "circuit.max_average_cycles",
              {"at least circuit.average_cycles (8)"});
  ExpectError("[circuit]\n\nmax_average_cycles = 5000\n", 3, "circuit.max_average_cycles", {"out of range [2, 4096]"});
  ExpectError("[circuit]\nscatter_pilot_cycles = 4\n", 2, "circuit.scatter_pilot_cycles",
              {"out of range [16, 4096]", "pilot"});
  ExpectError("[circuit]\naveraging = 1\n", 2, "circuit.averaging", {"wrong type integer"});
}

TEST(Scene, DisallowedValueListsAllowedOnes) {
  ExpectError("[force]\nmodel = \"edem\"\n", 2, "force.model", {"\"full\"", "\"reduced\"", "\"cached\""});
}

TEST(Scene, SyntaxErrorAndMissingFile) {
  ExpectError("[vibration\nfreq_hz = 11\n", 1, "", {"TOML syntax error"});
  try {
    LoadScene("/nonexistent/scene.toml");
    ADD_FAILURE();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scene.toml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos);
  }
}

std::string DataDir() {
  const char* d = std::getenv("SEEDSIM_DATA_DIR");
  return d ? d : ".";
}

TEST(Scene, EveryKeyIsDocumentedInScenesReadme) {
  std::ifstream in(DataDir() + "/scenes/README.md");
  ASSERT_TRUE(in) << "scenes/README.md not found under " << DataDir();
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const auto& [key, doc] : SceneKeys()) EXPECT_NE(text.find("`" + key + "`"), std::string::npos) << key;
}

// Every documented numeric default is the one the code uses (an empty scene).
TEST(Scene, DocumentedDefaultsAreTheCodesDefaults) {
  const std::string path = (seedsim::testutil::PrivateTemp() / "defaults.toml").string();
  std::ofstream(path) << "[scene]\nname = \"defaults\"\n";
  const Scene s = LoadScene(path);
  const std::map<std::string, double> actual = {
      {"vibration.freq_hz", s.freq_hz},
      {"vibration.amp_mm", s.amp_mm},
      {"bed.patch_mm", s.patch_mm},
      {"bed.sensor_area_cm2", s.sensor_area_cm2},
      {"force.sample_hz", s.sample_hz},
      {"sensors.sensitivity_v_per_n", s.sensor.sensitivity_v_per_n},
      {"sensors.tray_mass_kg", s.sensor.carried_mass_kg},
      {"sensors.natural_freq_hz", s.sensor.natural_freq_hz},
      {"sensors.damping_ratio", s.sensor.damping_ratio},
      {"sensors.output_bias_v", s.sensor.output_bias_v},
      {"sensors.output_impedance_ohm", s.sensor.output_impedance_ohm},
      {"sensors.noise_v_per_sqrt_hz", s.sensor.noise_v_per_sqrt_hz},
      {"sensors.noise_bandwidth_hz", s.noise_bandwidth_hz},
      {"circuit.reltol", s.reltol},
      {"circuit.temperature_c", s.temperature_c},
      {"circuit.step_rel_tol", s.step_rel_tol},
      {"circuit.settle_tol_v", s.settle_tol_v},
      {"circuit.skipping_bed_average_cycles", double(s.skipping_bed_average_cycles)},
  };
  for (const auto& [key, value] : actual) {
    const std::string& doc = SceneKeys().at(key);
    const std::size_t at = doc.find("default ");
    ASSERT_NE(at, std::string::npos) << key;
    EXPECT_DOUBLE_EQ(std::stod(doc.substr(at + 8)), value) << key << ": documented \"" << doc << "\"";
  }
  // The chain's design (netlists/README.md) assumes S = 20 mV/N.
  EXPECT_DOUBLE_EQ(sensors::SensorParams{}.sensitivity_v_per_n, 0.02);
}

TEST(Scene, ExampleScenesLoad) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(DataDir() + "/scenes")) {
    if (e.path().extension() != ".toml") continue;
    EXPECT_NO_THROW(LoadScene(e.path().string())) << e.path();
    ++n;
  }
  EXPECT_GE(n, 3);
}

}  // namespace
}  // namespace seedsim::scene
