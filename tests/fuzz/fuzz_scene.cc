// libFuzzer target: the scene parser on arbitrary text. A SceneError is the
// expected answer to bad input; anything else escaping (another exception,
// a crash, a sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "scene/scene.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const seedsim::scene::Scene s = seedsim::scene::ParseScene(text, "fuzz.toml");
    // Invariants of an accepted scene.
    if (!seedsim::scene::SceneNameProblem(s.name).empty()) std::abort();
    if (s.sma_g_cm2.empty()) std::abort();
    for (const auto& [name, v] : s.params)
      if (name.empty() || !(v == v)) std::abort();
  } catch (const seedsim::scene::SceneError&) {
  }
  return 0;
}
