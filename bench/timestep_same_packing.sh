#!/usr/bin/env bash
# The driven run's time step alone: each packing of a finished time-step study's first point
# (prepared at its dt) driven again at the other points' steps_per_collision, so that the
# packing is the same and only the driven run's dt changes (the study itself changes both: the
# preparation's dt is part of the packing).
#   bench/timestep_same_packing.sh STUDY_OUT BASE_CASE "35 25 20" [OUT]
# Prints a table of c, D (two-wave E) per seed and N; the runs go to OUT (default a temporary).
set -euo pipefail
cd "$(dirname "$0")/.."
study=$1 base=$2 ns=$3 out=${4:-$(mktemp -d)}
mkdir -p "$out"
bin=build/release/granwave
echo "| seed | N | c (E, two-wave) | D |"
echo "|---|---|---|---|"
for d in "$study"/p00_s*; do
  [ -d "$d" ] || continue
  seed=${d##*_s}
  for n in $ns; do
    c="$out/s${seed}_n$n.toml"
    { cat "$base"; printf '\n'; } | python3 -c "
import sys, re
t = sys.stdin.read()
t = re.sub(r'(?m)^seed = .*$', 'seed = $seed', t) if re.search(r'(?m)^seed = ', t) else t.replace('[system]', '[system]\nseed = $seed', 1)
t = re.sub(r'(?m)^steps_per_collision = .*$', '', t)
t = t.replace('[dem]', '[dem]\nsteps_per_collision = $n', 1) if '[dem]' in t else t + '\n[dem]\nsteps_per_collision = $n\n'
print(t)" > "$c"
    "$bin" run "$c" --packing "$d/dem/packing.gwp" --out "$out/s${seed}_n$n" --no-report > /dev/null 2>&1
    python3 -c "
import json; f = json.load(open('$out/s${seed}_n$n/fit/fit.json'))['E']['two-wave']
print('| $seed | $n | %.4f | %.4f |' % (f['c'], f['D']))"
  done
done
