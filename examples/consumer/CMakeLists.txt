# A program that uses an installed seedsim through find_package(seedsim).
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<seedsim prefix>
#   cmake --build build-consumer && ./build-consumer/seedsim_one_reading
cmake_minimum_required(VERSION 3.25)
project(seedsim_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(seedsim 0.1 REQUIRED)
message(STATUS "seedsim ${seedsim_VERSION}, data in ${seedsim_DATA_DIR}")

add_executable(seedsim_one_reading one_reading.cc)
target_link_libraries(seedsim_one_reading PRIVATE seedsim::seedsim)
install(TARGETS seedsim_one_reading RUNTIME DESTINATION bin)
