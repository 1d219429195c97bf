// seedsim::sensors — the counter-based normal generator of the sensor noise.
//
// Every noise sample is a pure function of (noise seed, stream, sample
// index): draw i of a stream is SplitMix64's output at position i of a
// generator keyed by the stream (Steele, Lea & Flood 2014; the 64-bit mixing
// function applied to key + i · 0x9E3779B97F4A7C15), turned into a standard
// normal by a 256-layer ziggurat (Marsaglia & Tsang 2000) whose layers are
// solved for at first use so that they have equal areas to rounding. The
// ziggurat is exact in distribution (up to the 53-bit resolution of its
// uniforms): the rare rejections (about 1 % of samples) and the tail beyond
// r = 3.654 draw further words from a sub-stream keyed by (key, i), so the
// sample stays a function of i alone. Nothing depends on the order of calls
// or on threads: samples may be drawn in any order, concurrently.
//
// Thread-safety: pure functions; the layer table is built once, on first use,
// under the C++ static-initialisation guarantee.
#pragma once

#include <cstddef>
#include <cstdint>

namespace seedsim::sensors {

// The key of noise stream `stream` (sensor 1 uses 1, sensor 2 uses 2) of
// SensorPairOptions::noise_seed: distinct (seed, stream) pairs give
// unrelated keys.
std::uint64_t NoiseStreamKey(std::uint64_t noise_seed, std::uint64_t stream);

// Sample `index` of the standard normal stream `key` (mean 0, variance 1,
// dimensionless).
double StandardNormal(std::uint64_t key, std::uint64_t index);

// Samples first, first + 1, ..., first + count − 1 of stream `key` into
// out[0 .. count): the same values as StandardNormal, drawn in one loop.
void StandardNormals(std::uint64_t key, std::uint64_t first, std::size_t count, double* out);

}  // namespace seedsim::sensors
