#!/usr/bin/env bash
# The accuracy-per-cost targets in one quiet sitting, recorded in bench/results/targets-<stamp>/:
# fig3 end to end from an empty packing cache, twice (bench/letter_run.sh), the six-case letter
# study from an empty cache once (`granwave run cases/letter`, its default --jobs), the hour's
# LAMMPS rates beside granwave's (bench/dem_vs_lammps.sh, REPS=1 unless set) and the continuum
# benchmarks (bench/run_continuum.sh). Nothing else should run meanwhile.
#   bench/targets.sh [THREADS]        default 2
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-2}
dest=bench/results/targets-$(date +%Y%m%d-%H%M)
mkdir -p "$dest"
log=$dest/targets.log
echo "# bench/targets.sh $threads at $(git describe --always --dirty), $(date -u +%FT%TZ)" > "$log"
for i in 1 2; do
  bench/letter_run.sh cases/letter/fig3.toml "$threads" > /dev/null 2>&1
  rec=$(ls -dt bench/results/letter-fig3-run-* | head -1)
  echo "fig3 end to end $i: $(grep -m1 'Elapsed (wall clock)' "$rec/run.log" | awk '{print $NF}') ($rec)" >> "$log"
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
build/release/granwave run cases/letter --out "$work/out" --packing-cache "$work/cache" --threads "$threads" \
  > "$dest/letter-study.log" 2>&1 || echo "letter study: exit $?" >> "$log"
echo "letter study (six cases, one packing) end to end: $(($(date +%s) - start)) s" >> "$log"
cp "$work/out/study.json" "$dest/letter-study.json" 2>/dev/null || true
REPS=${REPS:-1} bench/dem_vs_lammps.sh > "$dest/dem-vs-lammps.txt" 2>&1 || echo "dem_vs_lammps: exit $?" >> "$log"
bench/run_continuum.sh > "$dest/continuum.txt" 2>&1 || echo "run_continuum: exit $?" >> "$log"
cat "$log"
