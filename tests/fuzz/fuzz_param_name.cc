// libFuzzer target: the circuit.params name grammar. An accepted name must
// be a plain name (what the grammar promises); a refusal's reason printable.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "scene/param_name.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string name(reinterpret_cast<const char*>(data), size);
  const std::string why = seedsim::scene::ParamNameProblem(name);
  if (why.empty()) {
    if (name.empty() || name.size() > seedsim::scene::kMaxParamNameLength) std::abort();
    if (!seedsim::scene::IsAlterableDeviceLetter(name[0])) std::abort();
    for (std::size_t i = 0; i < name.size(); ++i) {
      const char c = name[i];
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
      if (!ok) std::abort();                                          // no space, ';', '`', quote, newline, ...
      if (c == '.' && (i + 1 == name.size() || name[i + 1] == '.')) std::abort();
    }
  } else {
    for (char c : why)
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) std::abort();
  }
  for (char c : seedsim::scene::Printable(name))
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) std::abort();
  return 0;
}
