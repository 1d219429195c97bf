// seedsim::analysis::FftwPlannerLock — the one lock around FFTW's planner.
//
// FFTW's planner (fftw_plan_*, fftw_destroy_plan) is not thread-safe, while
// executing a plan with the new-array interface is. Every FFTW plan made in
// seedsim is made and destroyed under this lock (internal header, not
// installed).
#pragma once

#include <mutex>

namespace seedsim::analysis {
std::mutex& FftwPlannerLock();
}  // namespace seedsim::analysis
