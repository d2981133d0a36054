#!/usr/bin/env bash
# bench/vcpu_probe: its JSON (every loop, a positive rate per CPU alone and at once, as many
# rates as CPUs), its table, and bad input (exit 2, the flag and the rule named).
set -u
probe=$1
source "$(dirname "$0")/check_lib.sh"
"$probe" --seconds 0.05 --json > "$tmp/p.json" 2> "$tmp/p.err"
check "the probe exits 0" test $? -eq 0
check "its JSON: four loops, a positive rate per CPU alone and at once" /usr/bin/python3 - "$tmp/p.json" <<'PY'
import json, os, sys
j = json.load(open(sys.argv[1]))
cpus = sorted(os.sched_getaffinity(0))
ok = j["cpus"] == cpus and sorted(j["loops"]) == ["dram", "fma", "l2", "l3"]
for name, l in j["loops"].items():
    ok = ok and len(l["alone"]) == len(cpus) == len(l["at_once"]) and all(r > 0 for r in l["alone"] + l["at_once"])
sys.exit(0 if ok else 1)
PY
first=$(/usr/bin/python3 -c 'import os; print(min(os.sched_getaffinity(0)))')
"$probe" --seconds 0.05 --cpus "$first" > "$tmp/t.txt"
check "one CPU: a table of four loops" test "$(grep -cE '^(fma|l2|l3|dram) ' "$tmp/t.txt")" -eq 4
bad() {  # bad NAME PATTERN ARGS...
  local name=$1 pattern=$2
  shift 2
  "$probe" "$@" > /dev/null 2> "$tmp/bad.err"
  check "$name: exit 2" test $? -eq 2
  check "$name: the message says why" grep -qF -- "$pattern" "$tmp/bad.err"
}
bad "zero seconds" "--seconds 0: must be a number of seconds in (0, 60]" --seconds 0
bad "seconds not a number" "--seconds x: must be" --seconds x
bad "a CPU this process may not use" "--cpus $first,4096: '4096' is not a CPU this process may run on" --cpus "$first,4096"
bad "a CPU twice" "--cpus $first,$first: CPU $first twice" --cpus "$first,$first"
bad "an unknown flag" "unknown argument --fast" --fast
bad "a flag without its value" "--cpus: needs a value" --cpus
finish
