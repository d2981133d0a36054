#!/usr/bin/env bash
# Installs the Debian packages, builds, and runs the main job on the default case with its
# report and plots. Until the DEM lands, the main job is the continuum reference case:
# the letter's c = 0.025, D = 0.01, lambda = L, f = 30 Hz in the 40,000-disk strip.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset release
cmake --build --preset release
out=${1:-out/reference}
./build/release/granwave continuum cases/validation/reference_continuum_dirichlet.toml --out "$out"
/usr/bin/python3 scripts/plot_profile.py "$out"
echo "report: $out/report.md"
