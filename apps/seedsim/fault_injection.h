// Test-only fault injection for `seedsim montecarlo` (apps/seedsim/README.md,
// "Test-only environment"): the SEEDSIM_TEST_* variables, read here by the
// program (never by the library), become RunOptions::before_sample.
#pragma once

#include <cstdint>
#include <functional>

namespace seedsim::app {

// The hook the variables ask for, or an empty function when none is set:
//   SEEDSIM_TEST_CRASH_SAMPLES=3,5   the worker aborts when it starts sample 3 or 5
//   SEEDSIM_TEST_CRASH_ONCE_DIR=DIR  ...only the first time (marker files in DIR)
//   SEEDSIM_TEST_HANG_SAMPLES=4      the worker hangs (for the timeout path)
// Throws UsageError for a list that is not comma-separated integers.
std::function<void(std::int64_t index)> FaultInjectionFromEnvironment();

}  // namespace seedsim::app
