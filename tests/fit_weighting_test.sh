#!/usr/bin/env bash
# bench/fit_weighting_mc.py: --fields measures a fields file's block noise in the signal's own
# frame (a file made here with amplitude noise exactly 3 times its phase noise must read 3.00);
# the Monte Carlo's frame-invariant weightings fit data turned by 1.1 rad as they fit it
# unturned (the same draws) while separate Re/Im weights do not (needs SciPy, from
# scripts/install-deps.sh --bench; without it that part is skipped and says so); bad input
# exits 2.
# Usage: fit_weighting_test.sh SOURCE_DIR
set -uo pipefail
src=$1
# shellcheck source=tests/check_lib.sh
source "$(dirname "$0")/check_lib.sh"
mc=$src/bench/fit_weighting_mc.py

/usr/bin/python3 - "$tmp/f.nc" <<'PY'
import sys, numpy as np, netCDF4
w, blocks, discard, nz, nx = 4, 8, 1, 10, 8
f = netCDF4.Dataset(sys.argv[1], "w")
for k, v in dict(windows_per_period=w, blocks=blocks, discard_periods=discard, mode=1).items():
    f.setncattr(k, v)
f.createDimension("time", None); f.createDimension("z", nz); f.createDimension("x", nx)
e = f.createVariable("E", "f8", ("time", "z", "x"))
z = np.arange(nz) / nz
p = (1.0 + z) * np.exp(-2j * z)            # a profile with its own phase at each height
u = p / abs(p)
s = np.array([1, -1, 1, -1, 1, -1, 1, -1.0])  # along-signal pattern of the blocks
t = np.array([1, 1, -1, -1, 1, 1, -1, -1.0])  # across, the same sum of squares
x = np.arange(nx)
i = 0
for b in range(-1, blocks):                # the discarded period first, then one per block
    for j in range(w):
        noise = 0 if b < 0 else 0.01 * (3 * s[b] + 1j * t[b]) * u
        c = (p + noise) * np.exp(2j * np.pi * i / w)
        e[i] = np.real(c[:, None] * np.exp(2j * np.pi * x[None, :] / nx))
        i += 1
f.close()
PY
/usr/bin/python3 "$mc" --fields "$tmp/f.nc" > "$tmp/fields.out" 2> "$tmp/fields.err"
check "--fields exits 0" test $? -eq 0
cat "$tmp/fields.err"
check "--fields reads amplitude noise 3.00 times the phase noise" grep -q "pooled over the inner heights: 3.00$" "$tmp/fields.out"
check "--fields: 8 blocks of 1 period, 10 heights" grep -q "8 blocks of 1 periods, 10 heights" "$tmp/fields.out"

if /usr/bin/python3 -c "import scipy" 2> /dev/null; then
  for phi in 0 1.1; do
    /usr/bin/python3 "$mc" --aniso 2.2 --trials 6 --phi "$phi" > "$tmp/mc$phi.out"
    check "the Monte Carlo (turn $phi) exits 0" test $? -eq 0
  done
  for wt in iso full true; do
    check "$wt weights fit the turned data as the unturned" \
      test "$(grep "| $wt |" "$tmp/mc0.out")" = "$(grep "| $wt |" "$tmp/mc1.1.out")"
  done
  check "separate Re/Im weights do not" \
    test "$(grep "| diag |" "$tmp/mc0.out")" != "$(grep "| diag |" "$tmp/mc1.1.out")"
  check "four weightings, one row each" test "$(grep -c "^| 2.2 |" "$tmp/mc0.out")" -eq 4
else
  echo "SciPy is not installed (scripts/install-deps.sh --bench): the Monte Carlo's checks skipped"
fi
check_rejects "two blocks" "--blocks must be >= 3" /usr/bin/python3 "$mc" --blocks 2
check_rejects "a zero anisotropy" "every --aniso > 0" /usr/bin/python3 "$mc" --aniso 0
finish
