# Progress of long work: reported by library code through a callback, rendered by programs.
add_library(seedsim_progress progress.cc)
seedsim_component(seedsim_progress)
target_link_libraries(seedsim_progress PUBLIC seedsim_base Threads::Threads)
seedsim_test(progress_test SOURCES progress_test.cc LIBS seedsim_progress LABELS progress)
