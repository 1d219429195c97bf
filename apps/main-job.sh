#!/usr/bin/env bash
# README command (1): installs dependencies if missing, builds seedsim and runs
# the main job: the default calibration scene, writing reports/calibration/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >&2
cmake --build build -j"$(nproc)" --target seedsim >&2
./build/apps/seedsim calibrate calibration/default.toml --out reports/calibration --jobs "$(nproc)" "$@"
