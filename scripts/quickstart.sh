#!/usr/bin/env bash
# Installs the Debian packages, builds, and runs the main job on the default quick case:
# `granwave run cases/quick.toml` (a 2,750-disk column driven as a flat piston: packing,
# driven DEM, analysis, plane and two-wave fits of E and T, the continuum with the fitted
# c, D, and report.html with its figures). A few minutes on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release
cmake --build --preset release
out=${1:-out/quick}
./build/release/granwave run cases/quick.toml --out "$out"
echo "report: $out/report.html"
