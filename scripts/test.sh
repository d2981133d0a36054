#!/usr/bin/env bash
# Installs the Debian packages, builds with warnings as errors, and runs the default test
# suite (a few minutes; the long validation tests are opt-in: ctest --preset validation).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset ci
cmake --build --preset ci
ctest --preset ci
