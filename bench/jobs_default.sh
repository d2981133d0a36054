#!/usr/bin/env bash
# Which is faster for a study on this machine: one two-thread run at a time (--jobs 1) or two
# one-thread runs at once (--jobs 2)? The study's whole wall time from a warm packing cache
# (its packings prepared before the first timing), alternating the two, REPS times each.
#   bench/jobs_default.sh [STUDY] [REPS] [CACHE]
set -euo pipefail
cd "$(dirname "$0")/.."
study=${1:-cases/studies/small/amplitude-small.toml} reps=${2:-2} cache=${3:-$(mktemp -d)}
bin=build/release/granwave
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" run "$study" --out "$tmp/warm" --packing-cache "$cache" --no-report > /dev/null 2>&1 || true
echo "| rep | --jobs 1 --threads 2 [s] | --jobs 2 --threads 2 [s] |"
echo "|---|---|---|"
overheads=()
for r in $(seq 1 "$reps"); do
  row="| $r |"
  for jobs in 1 2; do
    rm -rf "$tmp/out"
    t0=$(date +%s.%N)
    "$bin" run "$study" --out "$tmp/out" --packing-cache "$cache" --threads 2 --jobs "$jobs" --no-report > /dev/null 2>&1
    t=$(python3 -c "print(f'{$(date +%s.%N) - $t0:.1f}')")
    row="$row $t |"
    # The runner's own cost, one run at a time: the wall time beyond the runs' stages, per run.
    [ "$jobs" = 1 ] && overheads+=("$(python3 -c "
import json, glob
runs = glob.glob('$tmp/out/p*_s*/run.json')
st = sum(v['wall_seconds'] for f in runs for v in json.load(open(f)).get('stages', {}).values())
print(f'{($t - st) / len(runs):.2f}')")")
  done
  echo "$row"
done
echo
echo "The runner beyond the stages, one run at a time (--jobs 1): ${overheads[*]} s per run"
echo "(the study's own reading, joint fits and study.json included)"

