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
# Each case again with its first 70 periods left out (the first 10 and 60 more: past fig4a's and
# fig4b's transients), 8 blocks of the 130 periods left.
for case in fig3 fig4a_lambda125 fig4b_lambda62 fig4c_15hz fig4d_60hz piston_k0; do
  "$gw" analyse "$src/$case/dem/fields.nc" --out "$out/$case-d70" --discard-periods 70 > /dev/null 2>&1
  "$gw" fit "$out/$case-d70/profile_E.csv" --model two-wave --json > "$out/$case-d70/fit.json" 2> "$out/$case-d70/fit.log"
done
# The joint fits over the six E profiles, periods 10-200 and 70-200, with and without D = D0 omega^beta.
for v in b8 d70; do
  files=$(for case in fig3 fig4a_lambda125 fig4b_lambda62 fig4c_15hz fig4d_60hz piston_k0; do echo "$out/$case-$v/profile_E.csv"; done)
  "$gw" fit $files --json > "$out/joint-$v.json" 2> /dev/null
  "$gw" fit $files --d-power --json > "$out/joint-dpower-$v.json" 2> /dev/null
done
