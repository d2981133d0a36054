#!/usr/bin/env bash
# Builds and runs the continuum benchmarks; records CSV with the command and the machine in
# bench/results/continuum-<date>.csv. Arg 0 = Dirichlet top, 2 = absorbing top.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset release > /dev/null
cmake --build --preset release --target bench_continuum bench_fit > /dev/null
mkdir -p bench/results
out=bench/results/continuum-fit-$(date +%Y%m%d).csv
{
  echo "# command: build/release/bench/bench_continuum --benchmark_format=csv"
  echo "# date: $(date -u +%FT%TZ); revision: $(git describe --always --dirty)"
  echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem/{print $2}') GiB"
  build/release/bench/bench_continuum --benchmark_format=csv 2>/dev/null
  build/release/bench/bench_fit --benchmark_format=csv 2>/dev/null | tail -n +2
} | tee "$out"
