#!/usr/bin/env bash
# system.dimension = 3 (a minute; built where liblammps-dev is): the tiny slab prepared and
# driven through LAMMPS. What is checked against an independent answer: the preparation's
# geometry (nu at the target, every sphere between the walls, spheres' masses d^3); the static
# packing's mean wall-normal stress from the cells (LAMMPS' per-atom virial, averaged over y,
# per volume) against the force on the top wall per area that LAMMPS measured at the end of the
# preparation (force balance: without gravity, a static packing's sigma_zz is that pressure);
# 1 against 2 ranks; checkpoints and resume to the bit; granwave run end to end; and the own
# engine refusing a slab.
set -u
gw=$1
src=$2
mpiexec=$3
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
case=$src/tests/data/tiny3d.toml
"$gw" prepare "$case" --out "$tmp/p" > /dev/null 2> "$tmp/p.err"
check "granwave prepare of a slab exits 0" test $? -eq 0
check "... its packing a slab's (granwave-packing 3)" test "$(head -c 18 "$tmp/p/packing.gwp")" = "granwave-packing 3"
check "... at the target nu, relaxed and jammed (LAMMPS' wall force and contacts)" "$py" -c "
import re, sys
t = open('$tmp/p.err').read()
m = re.search(r'1200 spheres, L = 8 d, depth 3 d, gap ([0-9.]+) d, nu = ([0-9.]+), pressure ([0-9.e+-]+) m g/d\^2, ([0-9.]+) contacts per sphere, KE/sphere ([0-9.e+-]+)', t)
gap, nu, p, z, ke = map(float, m.groups()); print(nu, p, z, ke)
sys.exit(0 if abs(nu - 0.64) < 1e-6 and p > 0 and z > 4 and ke < 1e-4 else 1)"
check "... every sphere between the walls, walls square lattices, masses d^3 (the data file)" "$py" - "$tmp/p/packing.data" <<'PY'
import math, sys
text = open(sys.argv[1]).read()
atoms = text.split("Atoms")[1].split("Velocities")[0].strip().splitlines()[1:]
rows = [list(map(float, l.split()[:7])) for l in atoms if l.strip()]
top = [r for r in rows if r[1] == 3]; bot = [r for r in rows if r[1] == 2]; mob = [r for r in rows if r[1] == 1]
zt, zb = top[0][6], bot[0][6]
vol = sum(math.pi / 6 * r[2] ** 3 for r in mob)
nu = vol / (8 * 3 * (zt - zb - 1))
mass = all(abs(r[3] * math.pi / 6 * r[2] ** 3 - r[2] ** 3) < 1e-12 for r in rows)
ok = len(top) == len(bot) == 24 and len(mob) == 1200 and all(zb < r[6] < zt for r in mob) and abs(nu - 0.64) < 1e-6 and mass
ok = ok and all(0.95 <= r[2] <= 1.05 for r in mob) and all(0 <= r[4] < 8 and 0 <= r[5] < 3 for r in rows)
print(nu, len(mob)); sys.exit(0 if ok else 1)
PY
# The static packing barely driven (A = 1e-6 d) for one period. From the packing's positions
# alone (the data file; at rest the law's force is k_n delta along the line of centres): the
# force on the top wall per area, against LAMMPS' at the end of the preparation; and the mobile
# spheres' share of the contact virial, sum over their contacts of (1/2) r_ij^z F_ij^z (a wall
# contact's other half is the wall's) over the cells' volume, against the cells' mean sigma_zz
# in the first window. sigma_xz, which a static packing's mean does not carry, small beside it.
sed 's/^amplitude_d = 0.2/amplitude_d = 1e-6/' "$case" > "$tmp/still.toml"
"$gw" dem "$tmp/still.toml" --out "$tmp/still" --packing "$tmp/p/packing.gwp" --steps 1088 > /dev/null 2> "$tmp/still.err"
check "a slab's driven run exits 0" test $? -eq 0
check "the wall pressure and the cells' sigma_zz are the packing's statics within 0.2 %" "$py" - "$tmp/p/packing.data" \
  "$tmp/still/fields.nc" "$tmp/p.err" <<'PY'
import re, sys, netCDF4, numpy as np
text = open(sys.argv[1]).read()
atoms = text.split("Atoms")[1].split("Velocities")[0].strip().splitlines()[1:]
a = np.array([list(map(float, l.split()[:7])) for l in atoms if l.strip()])
d = netCDF4.Dataset(sys.argv[2]); kn = float(d.kn)
p = float(re.search(r'pressure ([0-9.e+-]+) m g/d\^2', open(sys.argv[3]).read()).group(1))
L, D = 8.0, 3.0
typ, r, pos = a[:, 1], a[:, 2] / 2, a[:, 4:7]
S = F = 0.0
for i in np.where(typ == 1)[0]:
    dx = pos[:, 0] - pos[i, 0]; dx -= L * np.round(dx / L)
    dy = pos[:, 1] - pos[i, 1]; dy -= D * np.round(dy / D)
    dz = pos[:, 2] - pos[i, 2]
    dist = np.sqrt(dx * dx + dy * dy + dz * dz); reach = r + r[i]
    for j in np.where((dist < reach) & (np.arange(len(a)) != i))[0]:
        fz = kn * (reach[j] - dist[j]) * dz[j] / dist[j]  # on j, from i (dz = z_j - z_i): r_ij^z F_ij^z = dz fz
        S += 0.5 * dz[j] * fz
        if typ[j] == 3: F += fz
gap = pos[typ == 3, 2][0] - pos[typ == 2, 2][0] - 1
szz, sxz, sxx = d['szz'][0].mean(), d['sxz'][0].mean(), d['sxx'][0].mean()
print('wall pressure: LAMMPS %.6g, statics %.6g; sigma_zz: cells %.6g, statics %.6g; sigma_xz %.3g' % (p, F / (L * D), szz, S / (L * D * gap), sxz))
ok = abs(F / (L * D) / p - 1) < 2e-3 and abs(szz / (S / (L * D * gap)) - 1) < 2e-3 and abs(sxz) < 0.05 * p and sxx > 0
ok = ok and d['szz'].granwave_units == 'm g / d^2' and d.dimension == 3
sys.exit(0 if ok else 1)
PY
sed 's/^checkpoint_periods = 2/checkpoint_periods = 2\ndump_interval = 4\nsample_interval = 4/' "$case" > "$tmp/dump.toml"
"$gw" dem "$tmp/dump.toml" --out "$tmp/l1" --packing "$tmp/p/packing.gwp" --steps 1088 > /dev/null 2>&1
"$mpiexec" --allow-run-as-root --oversubscribe -n 2 "$gw" dem "$case" --out "$tmp/l2" --packing "$tmp/p/packing.gwp" \
  --steps 1088 --threads 1 > /dev/null 2>&1
check "on 2 ranks it exits 0" test $? -eq 0
check "1 and 2 ranks alike, cell by cell, to 1e-9 (round-off in the sums' order)" "$py" -c "
import sys, json, netCDF4, numpy as np
a, b = netCDF4.Dataset('$tmp/l1/fields.nc'), netCDF4.Dataset('$tmp/l2/fields.nc')
ok = json.load(open('$tmp/l2/dem.json'))['ranks'] == 2 and json.load(open('$tmp/l2/dem.json'))['dimension'] == 3
for f in 'E', 'K', 'szz':
    r = np.abs(a[f][:] - b[f][:]).max() / np.abs(a[f][:]).max(); print(f, '%.2g' % r)
    ok = ok and a[f].shape == b[f].shape and r < 1e-9
sys.exit(0 if ok else 1)"
"$gw" coarse-grain "$tmp"/l1/dump/dump_*.lammpstrj --out "$tmp/cg" --period-steps 1088 --nx 4 --nz 16 --discard-periods 0 \
  --blocks 2 > /dev/null 2> "$tmp/cg.err"
check "the slab run's dump (x y z) coarse-grains to its E, T and K, y averaged" "$py" -c "
import sys, netCDF4, numpy as np
a, b = netCDF4.Dataset('$tmp/l1/fields.nc'), netCDF4.Dataset('$tmp/cg/fields.nc')
ok = a['E'].shape == b['E'].shape and np.abs(a['time'][:] - b['time'][:]).max() < 1e-12 and b.dimension == 3
for f in 'E', 'T', 'K':
    r = np.abs(a[f][:] - b[f][:]).max() / np.abs(a[f][:]).max()
    print('%s: %.2g' % (f, r), end='  ')
    ok = ok and r < 1e-13
print(); sys.exit(0 if ok else 1)"
# Killed after its first checkpoint and resumed: the uninterrupted run's fields to the bit.
sed 's/^checkpoint_periods = 2/checkpoint_periods = 1/' "$case" > "$tmp/ck.toml"
"$gw" dem "$tmp/ck.toml" --out "$tmp/full" --packing "$tmp/p/packing.gwp" --steps 3264 > /dev/null 2>&1
"$gw" dem "$tmp/ck.toml" --out "$tmp/k" --packing "$tmp/p/packing.gwp" --steps 3264 > /dev/null 2>&1 &
pid=$!
for _ in $(seq 1000); do [ -e "$tmp/k/lammps/checkpoint.json" ] && break; sleep 0.01; done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
check "the killed slab run left a checkpoint and no fields.nc" test -e "$tmp/k/lammps/checkpoint.json" -a ! -e "$tmp/k/fields.nc"
"$gw" dem "$tmp/ck.toml" --out "$tmp/k" --steps 3264 --resume > /dev/null 2>&1
check "... resumed, gives the uninterrupted run's fields to the bit" test "$(ncdump -v E,T,K,F,szz "$tmp/full/fields.nc" |
  sed -n '/^data:/,$p' | md5sum)" = "$(ncdump -v E,T,K,F,szz "$tmp/k/fields.nc" | sed -n '/^data:/,$p' | md5sum)"
"$gw" run "$case" --out "$tmp/run" --packing-cache "$tmp/cache" --no-report > /dev/null 2> "$tmp/run.err"
check "granwave run of the slab, prepared into the cache, exits 0" test $? -eq 0
check "... fits c and D and closes the continuum loop" "$py" -c "
import json, sys
r = json.load(open('$tmp/run/run.json')); j = json.load(open('$tmp/run/fit/fit.json'))
e = j['E'][j['E']['preferred']]; print('c %.4g D %.4g' % (e['c'], e['D']))
sys.exit(0 if r['ok'] and r['loop'] == 'ok' and r['packing']['dimension'] == 3 and e['c'] > 0 and e['D'] > 0 else 1)"
check_rejects "a slab on granwave's own engine" "dem.engine = granwave: must be \"lammps\" with system.dimension = 3" \
  "$gw" dem "$case" --out "$tmp/own" --packing "$tmp/p/packing.gwp" --engine granwave
sed 's/^depth_d = 3/depth_d = 3.5/' "$case" > "$tmp/depth.toml"
check_rejects "a depth that is not whole" "system.depth_d = 3.5: must be a whole number" "$gw" case "$tmp/depth.toml"
sed 's/^dimension = 3/dimension = 2/' "$case" > "$tmp/flat.toml"
check_rejects "a strip's case on a slab's packing" "system.dimension = 2: must be the packing's, 3" \
  "$gw" dem "$tmp/flat.toml" --out "$tmp/flat" --packing "$tmp/p/packing.gwp"
finish
