// seedsim::testutil — a private temporary folder for a test program (tests
// and tools only; header-only, not installed).
//
// PrivateTemp(): made on first use with mkdtemp under temp_directory_path()
// (a unique, unpredictable name, mode 0700, so parallel runs never collide
// and nothing can be planted at its name); removed with everything in it when
// the program exits normally. Thread-safe (a function-local static).
#pragma once

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

namespace seedsim::testutil {

inline const std::filesystem::path& PrivateTemp() {
  static const struct Folder {
    std::filesystem::path p;
    Folder() {
      std::string t = (std::filesystem::temp_directory_path() / "seedsim-test-XXXXXX").string();
      if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed for " + t);
      p = t;
    }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(p, ec);
    }
  } folder;
  return folder.p;
}

}  // namespace seedsim::testutil
