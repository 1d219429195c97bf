# Small pieces every layer uses: the log sink (library code never prints), the
# one number formatter, SplitMix64, the documented environment settings.
add_library(seedsim_base log.cc number_format.cc user_env.cc)
seedsim_component(seedsim_base)
target_link_libraries(seedsim_base PUBLIC Threads::Threads)
seedsim_test(base_test SOURCES base_test.cc LIBS seedsim_base LABELS base)
