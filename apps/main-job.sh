#!/usr/bin/env bash
# README command (1): installs dependencies if missing, builds seedsim and runs
# the main job, writing its report under reports/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >&2
cmake --build build -j"$(nproc)" --target seedsim >&2
./build/apps/seedsim chain --out reports/chain "$@"
