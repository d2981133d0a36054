#!/usr/bin/env bash
# dem.engine = "lammps" (seconds; built where liblammps-dev is): the tiny case driven through
# LAMMPS' library on 1 and 2 MPI ranks against granwave's own engine on the same packing in the
# textbook law: the whole strip's elastic and kinetic energy per window within 1 % over 2,048
# steps (a period at the textbook law's t_col / 50; the remaining difference is LAMMPS' one gamma_n per type pair against
# granwave's per-pair calibration); 1 against 2 ranks to 1e-9 (the decomposition changes only
# the order of LAMMPS' force sums and of the cell sums' reduction: round-off, which this chaotic
# system has not yet grown out of in 2,048 steps); the LAMMPS run's own dump coarse-grained
# back to its E, T and K; checkpoints and resume; and granwave run end to end through it.
set -u
gw=$1
src=$2
mpiexec=$3
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
{ cat "$src/tests/data/tiny_run.toml"; printf '\n[contact]\ndamping = "textbook"\n'; } |
  sed 's/^checkpoint_periods = 4/checkpoint_periods = 4\ndump_interval = 4\nsample_interval = 4/' > "$tmp/case.toml"
"$gw" prepare "$tmp/case.toml" --out "$tmp/p" --threads 2 > /dev/null 2>&1
check "the packing" test -s "$tmp/p/packing.gwp"
"$gw" dem "$tmp/case.toml" --out "$tmp/own" --packing "$tmp/p/packing.gwp" --steps 2048 --threads 2 > /dev/null 2>&1
check "the own engine's run" test -s "$tmp/own/fields.nc"
"$gw" dem "$tmp/case.toml" --out "$tmp/l1" --packing "$tmp/p/packing.gwp" --steps 2048 --engine lammps 2> "$tmp/l1.err" > /dev/null
check "the LAMMPS engine's run exits 0" test $? -eq 0
check "... says its engine" grep -q "^engine lammps" "$tmp/l1.err"
check "... its log.lammps holds the input and the end, not a record per sampling chunk" bash -c "
  [ \$(grep -c '^Loop time' '$tmp/l1/lammps/log.lammps') -le 2 ] && grep -q '^write_data' '$tmp/l1/lammps/log.lammps' &&
  [ \$(grep -c '^Loop time' '$tmp/l1/lammps/log.loop.lammps') -gt 10 ]"
"$mpiexec" --allow-run-as-root --oversubscribe -n 2 "$gw" dem "$tmp/case.toml" --out "$tmp/l2" --packing "$tmp/p/packing.gwp" \
  --steps 2048 --engine lammps --threads 1 > /dev/null 2>&1
check "the LAMMPS engine on 2 ranks exits 0" test $? -eq 0
period=$("$py" -c "import json; print(json.load(open('$tmp/l1/dem.json'))['steps_per_period'])")
check "dem.json names the engine and the ranks" "$py" -c "
import json, sys
j = json.load(open('$tmp/l2/dem.json'))
sys.exit(0 if j['engine'] == 'lammps' and j['ranks'] == 2 and j['steps'] == 2048 else 1)"
check "E and K per window within 1 % of the own engine's; 1 and 2 ranks alike to 1e-9" "$py" -c "
import sys, netCDF4, numpy as np
import json
own, l1, l2 = (netCDF4.Dataset('$tmp/%s/fields.nc' % d) for d in ('own', 'l1', 'l2'))
# (the textbook law's step: t_col / 50, 2,048 steps a period: one period of 16 windows)
w = 2048 * 16 // json.load(open('$tmp/l1/dem.json'))['steps_per_period']
ok = own['E'].shape == l1['E'].shape == l2['E'].shape == (w, 24, 4)
for f in 'E', 'K':
    a, b = own[f][:].mean(axis=(1, 2)), l1[f][:].mean(axis=(1, 2))
    r = np.abs(b / a - 1).max()
    r2 = np.abs(l2[f][:] - l1[f][:]).max() / np.abs(l1[f][:]).max()
    print('%s: LAMMPS / own - 1 up to %.2g; 2 ranks against 1, cell by cell: %.2g' % (f, r, r2))
    ok = ok and r < 0.01 and r2 < 1e-9
sys.exit(0 if ok else 1)"
"$gw" coarse-grain "$tmp"/l1/dump/dump_*.lammpstrj --out "$tmp/cg" --period-steps "$period" --nx 4 --nz 24 --discard-periods 0 \
  --blocks 2 > /dev/null 2>&1
check "the LAMMPS run's dump coarse-grains to its E, T and K" "$py" -c "
import sys, netCDF4, numpy as np
a, b = netCDF4.Dataset('$tmp/l1/fields.nc'), netCDF4.Dataset('$tmp/cg/fields.nc')
ok = a['E'].shape == b['E'].shape and np.abs(a['time'][:] - b['time'][:]).max() < 1e-12
for f in 'E', 'T', 'K':
    r = np.abs(a[f][:] - b[f][:]).max() / np.abs(a[f][:]).max()
    print('%s: %.2g' % (f, r), end='  ')
    ok = ok and r < 1e-13
print(); sys.exit(0 if ok else 1)"
# The paired case end to end with the LAMMPS engine (the preparation stays granwave's).
sed -i 's/^dump_interval = 4/dump_interval = 0\nengine = "lammps"/' "$tmp/case.toml"
"$gw" run "$tmp/case.toml" --out "$tmp/run" --packing "$tmp/p/packing.gwp" --no-report > /dev/null 2> "$tmp/run.err"
check "granwave run through the LAMMPS engine exits 0" test $? -eq 0
check "... and fits c and D" "$py" -c "
import json, sys
j = json.load(open('$tmp/run/fit/fit.json')); d = json.load(open('$tmp/run/dem/dem.json'))
e = j['E'][j['E']['preferred']]; print('c %.4g D %.4g' % (e['c'], e['D'])); sys.exit(0 if d['engine'] == 'lammps' and e['c'] > 0 and e['D'] > 0 else 1)"
# One case under mpiexec: the DEM on both ranks, the rest on rank 0. Its fields are the one-rank
# run's up to round-off, which this chaotic system grows over the run's 16 periods into a
# difference within the fits' errors (docs/lammps.md): c and D within 3 combined errors.
"$mpiexec" --allow-run-as-root --oversubscribe -n 2 "$gw" run "$tmp/case.toml" --out "$tmp/run2" --packing "$tmp/p/packing.gwp" \
  --no-report --threads 1 > /dev/null 2> "$tmp/run2.err"
check "mpiexec -n 2 granwave run of one case exits 0" test $? -eq 0
check "... prints its summary once" test "$(grep -c "granwave run: summary" "$tmp/run2.err")" -eq 1
check "... its DEM on 2 ranks, c and D the one-rank run's within their errors" "$py" -c "
import json, sys
def fit(d):
    j = json.load(open(d + '/fit/fit.json')); return j['E'][j['E']['preferred']]
a, b = fit('$tmp/run'), fit('$tmp/run2'); ranks = json.load(open('$tmp/run2/dem/dem.json'))['ranks']
ok = ranks == 2
for k in ('c', 'D'):
    z = abs(a[k] - b[k]) / (a[k + '_err']**2 + b[k + '_err']**2)**0.5; print(k, a[k], b[k], 'z %.2f' % z)
    ok = ok and z < 3
sys.exit(0 if ok else 1)"
# granwave run killed in its LAMMPS DEM and run again with --resume: the DEM resumed from its
# checkpoint, its fields the uninterrupted run's to the bit (checkpoints do not change the
# trajectory: LAMMPS is set up at every window's start either way).
sed 's/^checkpoint_periods = 4/checkpoint_periods = 1/' "$tmp/case.toml" > "$tmp/rk.toml"
"$gw" run "$tmp/rk.toml" --out "$tmp/rk" --packing "$tmp/p/packing.gwp" --no-report > /dev/null 2>&1 &
pid=$!
for _ in $(seq 1000); do [ -e "$tmp/rk/dem/lammps/checkpoint.json" ] && break; sleep 0.02; done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
check "the killed run left a LAMMPS checkpoint" test -e "$tmp/rk/dem/lammps/checkpoint.json" -a ! -e "$tmp/rk/dem/fields.nc"
"$gw" run "$tmp/rk.toml" --out "$tmp/rk" --packing "$tmp/p/packing.gwp" --no-report --resume > /dev/null 2> "$tmp/rk.err"
check "granwave run --resume exits 0" test $? -eq 0
check "... resuming the DEM from it" grep -q "resuming the DEM" "$tmp/rk.err"
check "... to the uninterrupted run's fields, to the bit" test "$(ncdump -v E,T,K,F,szz "$tmp/run/dem/fields.nc" |
  sed -n '/^data:/,$p' | md5sum)" = "$(ncdump -v E,T,K,F,szz "$tmp/rk/dem/fields.nc" | sed -n '/^data:/,$p' | md5sum)"
# Checkpoints through LAMMPS' restart files: killed (-9) after the first (at step 1,024 of
# 3,072) and resumed, the run's fields are the uninterrupted run's to the bit, its dump holds
# each frame once; SIGINT writes a checkpoint and says how to resume.
sed 's/^checkpoint_periods = 4/checkpoint_periods = 1\ndump_interval = 4/' "$src/tests/data/tiny_run.toml" > "$tmp/ck.toml"
"$gw" dem "$tmp/ck.toml" --out "$tmp/full" --packing "$tmp/p/packing.gwp" --steps 3072 --engine lammps > /dev/null 2>&1
"$gw" dem "$tmp/ck.toml" --out "$tmp/k" --packing "$tmp/p/packing.gwp" --steps 3072 --engine lammps > /dev/null 2>&1 &
pid=$!
for _ in $(seq 400); do [ -e "$tmp/k/lammps/checkpoint.json" ] && break; sleep 0.02; done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
check "the killed LAMMPS run left a checkpoint and no fields.nc" test -e "$tmp/k/lammps/checkpoint.json" -a ! -e "$tmp/k/fields.nc"
"$gw" dem "$tmp/ck.toml" --out "$tmp/k" --steps 3072 --engine lammps --resume > /dev/null 2>&1
check "the resumed LAMMPS run exits 0" test $? -eq 0
same_bits() {
  [ "$(ncdump -v E,T,K,F,szz "$tmp/full/fields.nc" | sed -n '/^data:/,$p' | md5sum)" = \
    "$(ncdump -v E,T,K,F,szz "$1/fields.nc" | sed -n '/^data:/,$p' | md5sum)" ]
}
check "... gives the uninterrupted run's fields to the bit" same_bits "$tmp/k"
check "... and leaves no checkpoint" test ! -e "$tmp/k/lammps/checkpoint.json" -a ! -e "$tmp/k/frames.bin"
"$gw" coarse-grain "$tmp"/k/dump/dump_*.lammpstrj --out "$tmp/kcg" --period-steps 1024 --nx 4 --nz 24 --discard-periods 0 \
  --blocks 2 > /dev/null 2>&1
check "... and its dump segments coarse-grain (each frame once)" test -s "$tmp/kcg/fields.nc"
"$gw" dem "$tmp/ck.toml" --out "$tmp/i" --packing "$tmp/p/packing.gwp" --steps 3072 --engine lammps > /dev/null 2> "$tmp/i.err" &
pid=$!
for _ in $(seq 400); do [ -e "$tmp/i/frames.bin" ] && [ "$(stat -c %s "$tmp/i/frames.bin")" -gt 0 ] && break; sleep 0.02; done
kill -INT $pid
wait $pid
check "SIGINT stops the LAMMPS run with exit 1" test $? -eq 1
check "... saying how to resume" grep -q -- "continue with --resume" "$tmp/i.err"
"$gw" dem "$tmp/ck.toml" --out "$tmp/i" --steps 3072 --engine lammps --resume > /dev/null 2>&1
check "... and resumed, gives the uninterrupted run's fields to the bit" same_bits "$tmp/i"
# The preparation through LAMMPS (preparation.engine = "lammps", --engine on prepare): the same
# start, compression and free relaxation. Its packing is another realisation of the protocol,
# so what is checked is what the protocol fixes: the volume fraction and the top wall at the
# target, every disk between the walls, the kinetic energy below relax_ke and a jammed packing
# (granwave's own evaluation of its contacts and pressure, within a factor of two of the own
# engine's packing from the same start: one tiny packing's pressure moves by tens of per cent
# with the relaxation's length); on 1 rank and under mpiexec on 2. Its packing key is not the
# own engine's; a run takes it from the cache.
"$gw" prepare "$src/tests/data/tiny_run.toml" --out "$tmp/own_prep" --threads 2 > /dev/null 2> "$tmp/own_prep.err"
"$gw" prepare "$src/tests/data/tiny_run.toml" --out "$tmp/lp1" --engine lammps > /dev/null 2> "$tmp/lp1.err"
check "granwave prepare --engine lammps exits 0" test $? -eq 0
"$mpiexec" --allow-run-as-root --oversubscribe -n 2 "$gw" prepare "$src/tests/data/tiny_run.toml" --out "$tmp/lp2" \
  --engine lammps > /dev/null 2>&1
check "... and on 2 ranks" test $? -eq 0
for d in lp1 lp2; do
  check "$d: the protocol's geometry (nu and the top wall at the target, every disk between the walls)" \
    "$py" - "$tmp/$d/packing.data" <<'PY'
import sys
text = open(sys.argv[1]).read()
atoms = text.split("Atoms")[1].split("Velocities")[0].strip().splitlines()[1:]
rows = [list(map(float, l.split()[:6])) for l in atoms if l.strip()]
top = [r[5] for r in rows if r[1] == 3]; bot = [r[5] for r in rows if r[1] == 2]; mob = [r for r in rows if r[1] == 1]
zt, zb = max(top), min(bot)
area = sum(3.141592653589793 * (r[2] / 2) ** 2 for r in mob)
nu = area / (10 * (zt - zb - 1))
ok = max(top) - min(top) < 1e-9 and all(zb < r[5] < zt for r in mob) and abs(nu - 0.9) < 1e-6 and len(mob) == 700
print(nu, len(mob)); sys.exit(0 if ok else 1)
PY
done
check "relaxed below relax_ke and jammed, its pressure near the own engine's (granwave's evaluation)" "$py" -c "
import re, sys
def line(f):
    t = open(f).read()
    m = re.search(r'nu = ([0-9.]+), pressure ([0-9.e+-]+) m g/d, ([0-9.]+) contacts per disk, KE/disk ([0-9.e+-]+)', t)
    return [float(g) for g in m.groups()]
a = line('$tmp/lp1.err'); o = line('$tmp/own_prep.err'); print(a, o)
nu, p, z, ke = a
sys.exit(0 if abs(nu - 0.9) < 1e-6 and ke < 1e-4 and z > 4.0 and 0.5 < p / o[1] < 2 else 1)"
sed 's/^\[preparation\]/[preparation]\nengine = "lammps"/' "$src/tests/data/tiny_run.toml" > "$tmp/lprep.toml"
check "... its packing key is not the own engine's" test "$("$gw" case "$tmp/lprep.toml" --packing-key)" != \
  "$("$gw" case "$src/tests/data/tiny_run.toml" --packing-key)"
"$gw" run "$tmp/lprep.toml" --out "$tmp/lrun" --packing-cache "$tmp/lcache" --no-report > /dev/null 2> "$tmp/lrun.err"
check "granwave run prepares it through LAMMPS into the cache" test $? -eq 0 -a -s "$tmp/lcache/$("$gw" case "$tmp/lprep.toml" --packing-key).gwp"
check "... and leaves no LAMMPS folder in the cache" bash -c "! ls -d '$tmp'/lcache/*.lammps 2> /dev/null"
sed 's/^\[preparation\]/[preparation]\nrelaxation = "fire"/' "$src/tests/data/tiny_run.toml" > "$tmp/fire.toml"
check_rejects "the LAMMPS preparation with FIRE" "preparation.relaxation = \"fire\": is granwave's own engine's" \
  "$gw" prepare "$tmp/fire.toml" --out "$tmp/fire" --engine lammps
check_rejects "--resume without a checkpoint" "no checkpoint to resume from" \
  "$gw" dem "$tmp/case.toml" --out "$tmp/l1" --engine lammps --resume
check_rejects "an unknown engine" "--engine = lmp: must be granwave or lammps" \
  "$gw" dem "$tmp/case.toml" --out "$tmp/x" --engine lmp
finish
