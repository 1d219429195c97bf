#!/usr/bin/env bash
# README command (2): installs dependencies if missing, builds seedsim (Release)
# and runs the whole ctest suite but the long end-to-end validation (label fidelity_long). Exit code 0 only if every test passes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >&2
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 1200 -LE fidelity_long
