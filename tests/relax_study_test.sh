#!/usr/bin/env bash
# bench/relax_study.sh on the tiny case (seconds): its table (one row per threshold, one column
# per skin), what the study's design promises (one compression, one relaxation trajectory
# stopped later for a lower threshold, one packing per threshold under every skin), bad input
# refused with exit 2 and nothing left behind, a second study in the same minute in a folder of
# its own, and an interrupted study leaving nothing behind.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
study=$src/bench/relax_study.sh
case_file=$src/tests/data/tiny_run.toml
res=$tmp/results
mkdir -p "$res"
export GRANWAVE=$gw RESULTS_DIR=$res THREADS=2

(cd "$tmp" && bash "$study" "$case_file" "1e-3 1e-4" "0.25 0.4") > "$tmp/study.out" 2> "$tmp/study.err"
check_study_run $? data-tiny_run-relax-study
for v in relax1e-3 relax1e-4; do
  check "$v: case file and the preparation's JSON" test -s "$d/$v.toml" -a -s "$d/$v.prepare.json"
  check "$v.toml sets relax_ke" grep -q "^relax_ke = ${v#relax}  # (relax_study.sh)" "$d/$v.toml"
  for s in 0.25 0.4; do
    for f in toml log fit.json run.json; do check "$v-skin$s.$f written" test -s "$d/$v-skin$s.$f"; done
    check "$v-skin$s.toml sets skin_d" grep -q "^skin_d = $s  # (relax_study.sh)" "$d/$v-skin$s.toml"
  done
done
check "table.md: a header, a rule and one row per threshold" "$py" - "$d/table.md" <<'PY'
import sys
rows = [l for l in open(sys.argv[1]) if l.startswith("|")]
ok = len(rows) == 4 and rows[2].startswith("| 1e-3 |") and rows[3].startswith("| 1e-4 |")
ok = ok and all(r.count("|") == 9 for r in rows) and "c, D at skin 0.4 d" in rows[0]
sys.exit(0 if ok else 1)
PY
check "one compression; the lower threshold stops the same trajectory later" "$py" - "$d" <<'PY'
import json, sys
a, b = (json.load(open(f"{sys.argv[1]}/relax{t}.prepare.json")) for t in ("1e-3", "1e-4"))
ok = a["compression_steps"] == b["compression_steps"] and b["relaxation_steps"] > a["relaxation_steps"]
ok = ok and a["kinetic_per_disk"] < 1e-3 and b["kinetic_per_disk"] < 1e-4
sys.exit(0 if ok else 1)
PY
check "each threshold's packing is driven under both skins, and the table is their fits" "$py" - "$d" <<'PY'
import json, sys
d = sys.argv[1]
table = open(f"{d}/table.md").read()
for t in ("1e-3", "1e-4"):
    p = json.load(open(f"{d}/relax{t}.prepare.json"))
    for s in ("0.25", "0.4"):
        r = json.load(open(f"{d}/relax{t}-skin{s}.run.json"))
        if r["packing"]["pressure"] != p["pressure"]: sys.exit(f"{t}/{s}: another packing")
        e = json.load(open(f"{d}/relax{t}-skin{s}.fit.json"))["E"]
        f = e[e["preferred"]]
        if f"{f['c']:.5f}, {f['D']:.5f}" not in table: sys.exit(f"{t}/{s}: fit not in the table")
PY

# A second study in the same minute gets a folder of its own (it had been moved into the
# first's): empty folders named for this minute and the next stand in for an earlier study.
mv "$d" "$tmp/first"
pre=()
for m in 0 60; do
  pre+=("$res/data-tiny_run-relax-study-$(date -d "@$(($(date +%s) + m))" +%Y%m%d-%H%M)")
  mkdir -p "${pre[-1]}"
done
(cd "$tmp" && bash "$study" "$case_file" "1e-3" "0.25") > /dev/null 2> "$tmp/second.err"
check "a second study exits 0" test $? -eq 0
check "a second study in the same minute writes a folder of its own" \
  bash -c "ls '$res' | wc -l | grep -qx 3 && ls '$res'/*-2/table.md > /dev/null"
check "and leaves the earlier study's folder alone" test -z "$(ls -A "${pre[0]}" "${pre[1]}" | grep -v '^/' | grep -v '^$')"
rm -rf "${res:?}"/*
mv "$tmp/first" "$d"

# Bad input: exit 2, a message naming the value, nothing written.
study_from_tmp() { (cd "$tmp" && bash "$study" "$@"); }
check_rejects "a zero threshold" "'0' in THRESHOLDS or SKINS: must be a positive number" study_from_tmp "$case_file" "1e-3 0" "0.25"
check_rejects "a skin that is not a number" "'abc' in THRESHOLDS or SKINS" study_from_tmp "$case_file" "1e-3" "abc"
check_rejects "a missing case" "no case file $tmp/nosuch.toml" study_from_tmp nosuch.toml
printf '[system]\nparticles = -5\n' > "$tmp/bad_case.toml"
check_rejects "a case granwave rejects" "particles" study_from_tmp "$tmp/bad_case.toml" "1e-3" "0.25"
GRANWAVE=$tmp/nosuch check_rejects "a missing binary" "GRANWAVE=$tmp/nosuch: not an executable" study_from_tmp "$case_file"
RESULTS_DIR=$tmp/nosuch check_rejects "a missing results directory" "RESULTS_DIR=$tmp/nosuch: no such directory" study_from_tmp "$case_file"
check "bad input left one study folder and no .part" test "$(ls "$res" | wc -l)" -eq 1

# Interrupted (SIGTERM during the first preparation): nothing left behind, nothing left running.
check_study_interrupted 1 "[g]ranwave .*$res/" "$case_file" "1e-6" "0.25"

finish
