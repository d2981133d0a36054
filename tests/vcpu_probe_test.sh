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
check_rejects "zero seconds" "--seconds 0: must be a number of seconds in (0, 60]" "$probe" --seconds 0
check_rejects "seconds not a number" "--seconds x: must be" "$probe" --seconds x
check_rejects "a CPU this process may not use" "--cpus $first,4096: '4096' is not a CPU this process may run on" "$probe" --cpus "$first,4096"
check_rejects "a CPU twice" "--cpus $first,$first: CPU $first twice" "$probe" --cpus "$first,$first"
check_rejects "an unknown flag" "unknown argument --fast" "$probe" --fast
check_rejects "a flag without its value" "--cpus: needs a value" "$probe" --cpus
finish
