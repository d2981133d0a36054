#!/usr/bin/env bash
# The jackknife block errors on the letter study's six runs (bench/results/letter-study-20261217's
# fields, kept in /tmp/letter17), 8 blocks (the default); fig3 also at 4, 12, 19 and 38 blocks.
set -eu
gw=${GRANWAVE:-build/release/granwave}
src=${SRC:-/tmp/letter17}
out=$1
for case in fig3 fig4a_lambda125 fig4b_lambda62 fig4c_15hz fig4d_60hz piston_k0; do
  for b in 8 $([ $case = fig3 ] && echo 4 12 19 38); do
    "$gw" analyse "$src/$case/dem/fields.nc" --out "$out/$case-b$b" --blocks $b > /dev/null 2>&1
    "$gw" fit "$out/$case-b$b/profile_E.csv" --model two-wave --json > "$out/$case-b$b/fit.json" 2> "$out/$case-b$b/fit.log"
  done
done
