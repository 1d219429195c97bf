// Reduced model against the full DEM at more held-out settings across the
// operating range (label dem_long; configure with -DSEEDSIM_LONG_TESTS=ON;
// about 10–20 min on two cores). Same criteria as the CI version in
// reduced_test.cc. None of these (f, A, κ) is a training point of the fit
// (bench/dem_fit.cc) and the insertion seeds differ from the fit's (2024).
#include <gtest/gtest.h>

#include "dem/reduced_validation.h"

namespace seedsim::dem {
namespace {

class ReducedVsFullLong : public ::testing::TestWithParam<validation::Setting> {};

TEST_P(ReducedVsFullLong, FirstHarmonicMeanForceAndPerCycleSpread) {
  validation::ExpectAgreement(GetParam(), {41, 42, 43}, 8, 0.03, 5.0, 0.03, 0.35);
}

INSTANTIATE_TEST_SUITE_P(HeldOut, ReducedVsFullLong,
                         ::testing::Values(validation::Setting{1, 10.0, 5.0, 1.0},    // Γ 2.01
                                           validation::Setting{1, 12.0, 4.0, 0.6},    // Γ 2.32
                                           validation::Setting{2, 12.5, 4.5, 1.4},    // Γ 2.83
                                           validation::Setting{1, 12.5, 5.0, 0.6},    // Γ 3.14
                                           validation::Setting{2, 13.0, 5.0, 0.6}));  // Γ 3.40
}  // namespace
}  // namespace seedsim::dem
