#!/usr/bin/env bash
# Alternating A/B of two granwave binaries on one driven packing (bench/NOTES.md's method on
# this noisy machine: the two see the same noise). Prints, per run, particle-steps/s and the
# force / integrate / neighbour seconds from dem.json, then the medians; and whether the two
# final states and the two runs' fields are bitwise identical (the engine's speed work is
# meant to keep them so).
#   bench/ab.sh OLD_BINARY NEW_BINARY [CASE] [PACKING] [THREADS] [STEPS] [REPS]
# Defaults: the shared 40,000-disk LAMMPS packing with bench/lammps_N40000.toml, 1 thread,
# 2,000 steps, 3 repeats.
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1 new=$2
case_file=${3:-bench/lammps_N40000.toml}
packing=${4:-../shared/anchors/lammps/data/packed_N40000.data}
threads=${5:-1} steps=${6:-2000} reps=${7:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for r in $(seq "$reps"); do
  for b in old new; do
    bin=$old; [ "$b" = new ] && bin=$new
    rm -rf "$work/$b"
    "$bin" dem "$case_file" --packing "$packing" --steps "$steps" --threads "$threads" --out "$work/$b" > /dev/null 2>&1
    /usr/bin/python3 -c "
import json; j = json.load(open('$work/$b/dem.json'))
print('$b', '%.4g' % j['particle_steps_per_second'], 'force %.3f' % j['force_seconds'],
      'integrate %.3f' % j['integrate_seconds'], 'neighbour %.3f' % j['neighbour_seconds'])" | tee -a "$work/rows"
  done
done
/usr/bin/python3 - "$work/rows" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
for b in ("old", "new"):
    v = [float(r[1]) for r in rows if r[0] == b]
    print(f"{b}: median {statistics.median(v):.4g} particle-steps/s over {len(v)} runs")
PY
# Final states: the packing files' arrays after their one-line JSON header (which names the
# build's revision, so the headers differ).
if cmp -s <(tail -n +3 "$work/old/final.gwp") <(tail -n +3 "$work/new/final.gwp"); then
  echo "final states: bitwise identical"
else
  echo "final states: differ"
fi
# Fields: the contact sums and the sampler do not feed back into the dynamics, so identical
# final states say nothing about them; compare every field's values (ncdump's data section,
# 17 significant digits: the bits of a double) too.
fields() { ncdump -p 17,17 -v E,T,K,F,sxx,sxz,szz "$1" | sed -n '/^data:/,$p'; }
if ! command -v ncdump > /dev/null; then
  echo "fields: not compared (no ncdump)"
elif cmp -s <(fields "$work/old/fields.nc") <(fields "$work/new/fields.nc"); then
  echo "fields: bitwise identical"
else
  echo "fields: differ"
fi
