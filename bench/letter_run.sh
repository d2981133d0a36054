#!/usr/bin/env bash
# The letter-scale run as bench/results records it: `granwave run CASE` end to end from an
# empty packing cache (preparation, driven DEM, analysis, fit, continuum, report) under
# /usr/bin/time -v, with the process's resident size polled each second and summarised per
# stage (the stage is told by the output folders present). Writes
# bench/results/<folder>-<case>-run-<stamp>/ (letter-fig3-run-... for the default) with
# run.log, rss.log, rss-by-stage.txt and the run's dem.json, fit.json, loop.json and run.json;
# the run's own output (its 735 MB of fields for fig3) stays in a temporary folder that is
# removed at the end unless KEEP=1.
#   bench/letter_run.sh [CASE] [THREADS]       defaults: cases/letter/fig3.toml, 2
set -euo pipefail
cd "$(dirname "$0")/.."
case_file=${1:-cases/letter/fig3.toml}
threads=${2:-2}
[ -f "$case_file" ] || { echo "bench/letter_run.sh: no case file $case_file" >&2; exit 2; }
cmake --preset release > /dev/null && cmake --build --preset release --target granwave > /dev/null
name=$(basename "$(dirname "$(realpath "$case_file")")")-$(basename "$case_file" .toml)  # letter-fig3
dest=bench/results/$name-run-$(date +%Y%m%d-%H%M)
k=2
while [ -e "$dest" ]; do  # a second run in the same minute (e.g. after one that failed at once)
  dest=bench/results/$name-run-$(date +%Y%m%d-%H%M)-$k
  k=$((k + 1))
done
work=$(mktemp -d)
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
mkdir -p "$dest"
bin=build/release/granwave
echo "# granwave run $case_file --out $work/out --packing-cache $work/cache --threads $threads (empty cache), under /usr/bin/time -v; revision $(git describe --always --dirty); $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)" > "$dest/run.log"
/usr/bin/time -v "$bin" run "$case_file" --out "$work/out" --packing-cache "$work/cache" --threads "$threads" >> "$dest/run.log" 2>&1 &
timer=$!
# A signal to the script stops the run as well (bench/waited.sh stops /usr/bin/time and its
# granwave; else granwave would run on, orphaned, into a removed folder); the record made so
# far stays, as for a run that failed.
source bench/waited.sh
waited_pids=$timer
# The granwave process is /usr/bin/time's child, whose resident size is polled.
gw=""
for _ in $(seq 50); do
  gw=$(pgrep -P "$timer" granwave || true)
  [ -n "$gw" ] && break
  sleep 0.1
done
t0=$(date +%s)
: > "$dest/rss.log"
while [ -n "$gw" ] && kill -0 "$gw" 2> /dev/null; do
  rss=$(awk '/^VmRSS/{print $2}' "/proc/$gw/status" 2> /dev/null || true)
  [ -n "$rss" ] && echo "$(($(date +%s) - t0)) $rss $(ls "$work/out" 2> /dev/null | tr '\n' ,)" >> "$dest/rss.log"
  sleep 1
done
rc=0
wait "$timer" || rc=$?
waited_pids=""
for f in dem/dem.json fit/fit.json loop.json run.json; do
  [ -f "$work/out/$f" ] && cp "$work/out/$f" "$dest/"
done
/usr/bin/python3 - "$dest/rss.log" > "$dest/rss-by-stage.txt" <<'PY'
import sys
stages = {}
for line in open(sys.argv[1]):
    r = line.split()
    if len(r) < 2:
        continue
    t, rss, key = int(r[0]), int(r[1]), (r[2] if len(r) > 2 else "")
    s = stages.setdefault(key, [t, t, 0])
    s[1], s[2] = t, max(s[2], rss)
print("# VmRSS of the granwave process polled each second; stage = the output folders present")
print("# from_s to_s peak_MB folders")
for key, (a, b, peak) in stages.items():
    print(f"{a} {b} {peak / 1024:.1f} {key}")
PY
grep -E "Elapsed \(wall|Maximum resident" "$dest/run.log" || true
cat "$dest/rss-by-stage.txt"
echo "recorded in $dest (exit status $rc)"
# The fig3 runs' table (bench/results/letter-fig3-runs/README.md, and the latest run in
# docs/results.md) is made from these folders (bench/letter_table.py).
if [ "$rc" -eq 0 ] && [[ "$(basename "$dest")" == letter-fig3-run-* ]]; then
  python3 bench/letter_table.py --update bench/results/letter-fig3-runs/README.md &&
  python3 bench/letter_table.py --last 1 --update docs/results.md && echo "updated the tables of letter runs"
fi
exit "$rc"
