#!/usr/bin/env bash
# bench/prep_study.sh on the tiny case (seconds): its table (one row per protocol, one pressure
# column per seed, the comparison with the first protocol computed from the preparations'
# JSON), what the study's design promises (each variant's case sets speed, threshold and seed;
# one seed's start is the same under every protocol), bad input refused with exit 2 and nothing
# left behind, and an interrupted study leaving nothing behind.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
study=$src/bench/prep_study.sh
case_file=$src/tests/data/tiny_run.toml
res=$tmp/results
mkdir -p "$res"
export GRANWAVE=$gw RESULTS_DIR=$res THREADS=2

(cd "$tmp" && bash "$study" "$case_file" "3 4 5" "0.5:1e-4 1.0:1e-3") > "$tmp/study.out" 2> "$tmp/study.err"
rc=$?
check "the study exits 0" test $rc -eq 0
[ $rc -eq 0 ] || tail -20 "$tmp/study.err"
dirs=("$res"/data-tiny_run-prep-study-*)
check "one study folder, named <folder>-<case>-prep-study-<stamp>" test ${#dirs[@]} -eq 1 -a -d "${dirs[0]}"
d=${dirs[0]}
check "no .part folder left" bash -c "! ls -d '$res'/*.part 2>/dev/null"
check "study.txt names the command and the revision" grep -q "prep_study.sh .*tiny_run.toml \"3 4 5\" \"0.5:1e-4 1.0:1e-3\"; THREADS=2; revision" "$d/study.txt"
for v in 0.5-1e-4 1.0-1e-3; do
  speed=${v%%-*} ke=${v#*-}
  for s in 3 4 5; do
    check "$v-seed$s: case file and the preparation's JSON" test -s "$d/$v-seed$s.toml" -a -s "$d/$v-seed$s.prepare.json"
    check "$v-seed$s.toml sets speed, threshold and seed" bash -c "
      grep -q '^compression_speed_d = $speed  # (prep_study.sh)' '$d/$v-seed$s.toml' &&
      grep -q '^relax_ke = $ke  # (prep_study.sh)' '$d/$v-seed$s.toml' &&
      grep -q '^seed = $s  # (prep_study.sh)' '$d/$v-seed$s.toml'"
  done
done
check "the preparations followed their protocols: the faster compression half the steps, each below its threshold" "$py" - "$d" <<'PY'
import json, sys
d = sys.argv[1]
for s in (3, 4, 5):
    a, b = (json.load(open(f"{d}/{v}-seed{s}.prepare.json")) for v in ("0.5-1e-4", "1.0-1e-3"))
    if abs(b["compression_steps"] / a["compression_steps"] - 0.5) > 0.01: sys.exit(f"seed {s}: compression steps")
    if not (a["kinetic_per_disk"] < 1e-4 and b["kinetic_per_disk"] < 1e-3): sys.exit(f"seed {s}: thresholds")
    if max(abs(a["volume_fraction"] - 0.9), abs(b["volume_fraction"] - 0.9)) > 1e-9: sys.exit(f"seed {s}: volume fraction")
# three seeds, three packings
if len({json.load(open(f"{d}/0.5-1e-4-seed{s}.prepare.json"))["pressure"] for s in (3, 4, 5)}) != 3:
    sys.exit("the seeds gave one packing")
PY
check "table.md: the rows and the comparison, recomputed from the JSON" "$py" - "$d" <<'PY'
import json, math, statistics, sys
d = sys.argv[1]
rows = [l for l in open(f"{d}/table.md") if l.startswith("|")]
if len(rows) != 7 or not rows[2].startswith("| 0.5 | 1e-4 |") or not rows[3].startswith("| 1.0 | 1e-3 |"):
    sys.exit("rows")
if any(r.count("|") != 10 for r in rows[:4]) or "pressure, seed 5" not in rows[0]: sys.exit("columns")
p = {v: [json.load(open(f"{d}/{v}-seed{s}.prepare.json"))["pressure"] for s in (3, 4, 5)]
     for v in ("0.5-1e-4", "1.0-1e-3")}
a, b = p["0.5-1e-4"], p["1.0-1e-3"]
for v, r in ((a, rows[2]), (b, rows[3])):
    if f"{statistics.mean(v):.3f} ± {statistics.stdev(v):.3f}" not in r or f"{v[1]:.3f}" not in r: sys.exit("pressures")
diff = statistics.mean(b) - statistics.mean(a)
t = diff / math.sqrt(statistics.variance(a) / 3 + statistics.variance(b) / 3)
pd = [y - x for x, y in zip(a, b)]
pt = statistics.mean(pd) / (statistics.stdev(pd) / math.sqrt(3))
cells = [x.strip() for x in rows[6].strip().strip("|").split("|")]
want = ["1.0 d/τ, relax_ke 1e-3", f"{diff:+.3f}", f"{diff / statistics.mean(a):+.1%}", f"{t:.2f}",
        f"{statistics.mean(pd):+.3f} ± {statistics.stdev(pd) / math.sqrt(3):.3f}", f"{pt:.2f}"]
cells[3] = cells[3].split(" (")[0]  # Welch's t without its degrees of freedom
if cells != want:
    sys.exit(f"comparison: {cells} against {want}")
PY

# Bad input: exit 2, a message naming the value, nothing written.
study_from_tmp() { (cd "$tmp" && bash "$study" "$@"); }
rm -rf "${res:?}"/*
check_rejects "a protocol without its threshold" "'0.5' in PROTOCOLS: must be SPEED:RELAX_KE" study_from_tmp "$case_file" "3 4" "0.5"
check_rejects "a zero speed" "'0:1e-4' in PROTOCOLS" study_from_tmp "$case_file" "3 4" "0:1e-4"
check_rejects "a seed that is not an integer" "'x' in SEEDS: must be a non-negative integer" study_from_tmp "$case_file" "3 x" "0.5:1e-4"
check_rejects "a single seed" "at least two, to tell a protocol from a seed" study_from_tmp "$case_file" "3" "0.5:1e-4"
check_rejects "a missing case" "no case file $tmp/nosuch.toml" study_from_tmp nosuch.toml
printf '[system]\nparticles = -5\n' > "$tmp/bad_case.toml"
check_rejects "a case granwave rejects" "particles" study_from_tmp "$tmp/bad_case.toml" "3 4" "0.5:1e-4"
GRANWAVE=$tmp/nosuch check_rejects "a missing binary" "GRANWAVE=$tmp/nosuch: not an executable" study_from_tmp "$case_file"
RESULTS_DIR=$tmp/nosuch check_rejects "a missing results directory" "RESULTS_DIR=$tmp/nosuch: no such directory" study_from_tmp "$case_file"
check "bad input left nothing" test -z "$(ls -A "$res")"

# Interrupted (SIGTERM during the first preparation): nothing left behind, nothing left running.
(cd "$tmp" && exec bash "$study" "$case_file" "3 4" "0.5:1e-8") > /dev/null 2>&1 &
pid=$!
sleep 1.5
kill -TERM $pid
wait $pid
check "an interrupted study exits non-zero" test $? -ne 0
check "an interrupted study stops its granwave too" bash -c "! pgrep -f -- '[g]ranwave .*prep-study' > /dev/null"
check "an interrupted study leaves no folder" test -z "$(ls -A "$res")"

finish
