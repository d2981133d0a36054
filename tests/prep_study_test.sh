#!/usr/bin/env bash
# bench/prep_study.sh with DRIVE=1 on the tiny case, driven more gently and for fewer periods
# (~20 s): its tables (one row per protocol, one pressure and one c, D column per seed, the
# comparison with the first protocol, all recomputed from the preparations' and fits' JSON),
# what the study's design promises (each variant's case sets speed, threshold and seed; each
# packing driven), bad input refused with exit 2 and nothing left behind, and an interrupted
# study leaving nothing behind.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
study=$src/bench/prep_study.sh
# The tiny case's 0.6 d piston overlaps its disks by more than dem.max_overlap_d (0.2 d) on some
# other packings (seed 5's under the case's protocol, seed 3's under 1.0 d/tau and 1e-3, by
# 0.20004 and 0.20032 d): half of it, for 8 periods.
mkdir -p "$tmp/data"
case_file=$tmp/data/tiny_soft.toml
sed 's/^\[drive\]$/[drive]\namplitude_d = 0.3/; s/^periods = 16$/periods = 8/; s/^discard_periods = 4$/discard_periods = 2/' \
  "$src/tests/data/tiny_run.toml" > "$case_file"
res=$tmp/results
mkdir -p "$res"
export GRANWAVE=$gw RESULTS_DIR=$res THREADS=2

(cd "$tmp" && DRIVE=1 bash "$study" "$case_file" "3 4 5" "0.5:1e-4 1.0:1e-3") > "$tmp/study.out" 2> "$tmp/study.err"
check_study_run $? data-tiny_soft-prep-study
check "study.txt names the command and the revision" grep -q "prep_study.sh .*tiny_soft.toml \"3 4 5\" \"0.5:1e-4 1.0:1e-3\"; THREADS=2 DRIVE=1; revision" "$d/study.txt"
for v in 0.5-1e-4 1.0-1e-3; do
  speed=${v%%-*} ke=${v#*-}
  for s in 3 4 5; do
    for f in toml prepare.json log fit.json run.json; do check "$v-seed$s.$f written" test -s "$d/$v-seed$s.$f"; done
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
    for v, p in (("0.5-1e-4", a), ("1.0-1e-3", b)):  # each driven run on its variant's packing
        if json.load(open(f"{d}/{v}-seed{s}.run.json"))["packing"]["pressure"] != p["pressure"]:
            sys.exit(f"{v}, seed {s}: driven on another packing")
# three seeds, three packings
if len({json.load(open(f"{d}/0.5-1e-4-seed{s}.prepare.json"))["pressure"] for s in (3, 4, 5)}) != 3:
    sys.exit("the seeds gave one packing")
PY
check "table.md: the rows and the comparison, recomputed from the JSON" "$py" - "$d" <<'PY'
import json, math, statistics, sys
d = sys.argv[1]
mean, sd = statistics.mean, statistics.stdev
cells = lambda row: [x.strip() for x in row.strip().strip("|").split("|")]
rows = [cells(l) for l in open(f"{d}/table.md") if l.startswith("|")]
if len(rows) != 13: sys.exit(f"{len(rows)} table rows")
vs, seeds = ("0.5-1e-4", "1.0-1e-3"), (3, 4, 5)
val = {}
for v in vs:
    for s in seeds:
        e = json.load(open(f"{d}/{v}-seed{s}.fit.json"))["E"]
        f = e[e["preferred"]]
        val.setdefault(v, {}).setdefault("c", []).append(f["c"])
        val[v].setdefault("D", []).append(f["D"])
        val[v].setdefault("pressure", []).append(json.load(open(f"{d}/{v}-seed{s}.prepare.json"))["pressure"])
for r, v in zip(rows[2:4], vs):
    p = val[v]["pressure"]
    want = [v.split("-", 1)[0], v.split("-", 1)[1]] + [f"{x:.3f}" for x in p] + [f"{mean(p):.3f} ± {sd(p):.3f}"]
    if r[:2] + r[4:8] != want or len(r) != 9: sys.exit(f"pressures: {r} against {want}")
name = lambda v: v.replace("-", " d/τ, relax_ke ", 1)
for r, v in zip(rows[6:8], vs):
    c, D = val[v]["c"], val[v]["D"]
    want = [name(v)] + [f"{a:.5f}, {b:.5f}" for a, b in zip(c, D)] + [f"{mean(c):.5f} ± {sd(c):.5f}", f"{mean(D):.5f} ± {sd(D):.5f}"]
    if r != want: sys.exit(f"fits: {r} against {want}")
for r, (q, n) in zip(rows[10:], (("pressure", 3), ("c", 6), ("D", 6))):
    a, b = val[vs[0]][q], val[vs[1]][q]
    diff = mean(b) - mean(a)
    t = diff / math.sqrt(statistics.variance(a) / 3 + statistics.variance(b) / 3)
    pd = [y - x for x, y in zip(a, b)]
    pt = mean(pd) / (sd(pd) / math.sqrt(3))
    want = [name(vs[1]), q, f"{diff:+.{n}f}", f"{diff / mean(a):+.1%}", f"{t:.2f}",
            f"{mean(pd):+.{n}f} ± {sd(pd) / math.sqrt(3):.{n}f}", f"{pt:.2f}"]
    r = r[:4] + [r[4].split(" (")[0]] + r[5:]  # Welch's t without its degrees of freedom
    if r != want: sys.exit(f"comparison: {r} against {want}")
PY

# Bad input: exit 2, a message naming the value, nothing written.
study_from_tmp() { (cd "$tmp" && bash "$study" "$@"); }
rm -rf "${res:?}"/*
check_rejects "a protocol without its threshold" "'0.5' in PROTOCOLS: must be SPEED:RELAX_KE" study_from_tmp "$case_file" "3 4" "0.5"
check_rejects "a zero speed" "'0:1e-4' in PROTOCOLS" study_from_tmp "$case_file" "3 4" "0:1e-4"
check_rejects "a seed that is not an integer" "'x' in SEEDS: must be a non-negative integer" study_from_tmp "$case_file" "3 x" "0.5:1e-4"
DRIVE=yes check_rejects "DRIVE neither 0 nor 1" "DRIVE=yes: must be 0 or 1" study_from_tmp "$case_file" "3 4" "0.5:1e-4"
check_rejects "a seed twice" "'4' twice in SEEDS" study_from_tmp "$case_file" "3 4 4" "0.5:1e-4"
check_rejects "a protocol twice" "'0.5:1e-4' twice in PROTOCOLS" study_from_tmp "$case_file" "3 4" "0.5:1e-4 0.5:1e-4"
check_rejects "a single seed" "at least two, to tell a protocol from a seed" study_from_tmp "$case_file" "3" "0.5:1e-4"
check_rejects "a missing case" "no case file $tmp/nosuch.toml" study_from_tmp nosuch.toml
printf '[system]\nparticles = -5\n' > "$tmp/bad_case.toml"
check_rejects "a case granwave rejects" "particles" study_from_tmp "$tmp/bad_case.toml" "3 4" "0.5:1e-4"
GRANWAVE=$tmp/nosuch check_rejects "a missing binary" "GRANWAVE=$tmp/nosuch: not an executable" study_from_tmp "$case_file"
RESULTS_DIR=$tmp/nosuch check_rejects "a missing results directory" "RESULTS_DIR=$tmp/nosuch: no such directory" study_from_tmp "$case_file"
check "bad input left nothing" test -z "$(ls -A "$res")"

# Interrupted (SIGTERM during the first preparation): nothing left behind, nothing left running.
check_study_interrupted 0 '[g]ranwave .*prep-study' "$case_file" "3 4" "0.5:1e-8"

finish
