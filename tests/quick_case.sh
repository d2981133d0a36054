#!/usr/bin/env bash
# Opt-in (label "validation", ~90 s): cases/quick.toml prepares, drives, and its elastic-energy
# profile fits to a damped wave (granwave fit exits 0 with status converged).
set -eu
gw=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
start=$(date +%s)
"$gw" prepare "$src/cases/quick.toml" --out "$tmp" --threads 2 > /dev/null 2>&1
"$gw" dem "$src/cases/quick.toml" --out "$tmp" --packing "$tmp/packing.gwp" --threads 2 > /dev/null 2>&1
"$gw" analyse "$tmp/fields.nc" --out "$tmp/an" > /dev/null 2>&1
"$gw" fit "$tmp/an/profile_E.csv" --json --out "$tmp/fit" > "$tmp/fit.json" 2> /dev/null
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 - "$tmp/fit.json" "$elapsed" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); t = int(sys.argv[2])
print(f"quick case: {t} s; q = {j['q']['re']:.4g} {j['q']['im']:+.4g}i, c = {j['c']:.4g} +- {j['c_err']:.2g}, D = {j['D']:.4g} +- {j['D_err']:.2g}")
ok = j["status"] == "converged" and t < 180
print("1 passed, 0 failed" if ok else "0 passed, 1 failed")
sys.exit(0 if ok else 1)
PY
