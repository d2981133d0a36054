#!/usr/bin/env bash
# granwave coarse-grain (seconds): LAMMPS text dumps into fields.nc. A dump carrying a known
# damped wave comes back to its c and D and its profile; K from velocities and masses; gzip
# reads as plain; bad input exits 2 and writes nothing; and a dump of granwave's own run
# (dem.dump_interval) coarse-grains to that run's E, T and K, also across a resumed run.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
# A LAMMPS dump whose disk pairs carry the exact damped plane wave in their overlaps
# (tests/synthetic_dump.py, c = D = 0.05, noise-free) coarse-grained into fields that analyse
# and fit give c and D back to round-off.
# fits_back NAME TOL [--period P]: a synthetic dump (c = D = 0.05) through coarse-grain,
# analyse and fit --model plane; c and D within TOL of 0.05.
fits_back() {
  local name=$1 tol=$2 period=${4:-320}
  "$py" "$src/tests/synthetic_dump.py" "$tmp/$name.dump" 0.05 0.05 "${@:3}"
  check "$name: coarse-grain reads the dump" "$gw" coarse-grain "$tmp/$name.dump" --out "$tmp/$name.cg" \
    --period-steps "$period" --discard-periods 1 --nx 8 --nz 12 2> /dev/null
  "$gw" analyse "$tmp/$name.cg/fields.nc" --out "$tmp/$name" > /dev/null 2>&1
  "$gw" fit "$tmp/$name/profile_E.csv" --model plane --json > "$tmp/$name.json" 2> /dev/null
  check "$name: the dump's c and D come back to $tol" "$py" -c "
import json, sys
j = json.load(open('$tmp/$name.json'))
print('c %.12g, D %.12g' % (j['c'], j['D']))
sys.exit(0 if abs(j['c'] / 0.05 - 1) < $tol and abs(j['D'] / 0.05 - 1) < $tol else 1)"
}
fits_back wave 1e-9
# The profile itself, not only its q: the dump's wave is sin(kx) Re[e^{i(qz + omega t)}], so
# P(z) = e^{iqz} at the cells' centres, phase and all. Each frame stands for the dump interval
# before it, and the windows' time coordinate is their frames' mean time (without it the phase
# would be off by omega * 5 / 2 steps = 0.049 rad). The amplitude is 1 to the window's
# four-frame mean (8e-4 here).
check "wave: the profile is e^{iqz}, phase to 1e-9 and amplitude to 2e-3" "$py" -c "
import sys
sys.path.insert(0, '$src/examples')
import numpy as np
from own_fields import plane_wave_q, read_profile
q = plane_wave_q(0.05, 0.05, 1.0, 2 * np.pi)
meta, prof = read_profile('$tmp/wave/profile_E.csv')
z, re, im = prof[:, :3].T
r = (re + 1j * im) / np.exp(1j * q * z)
print('|P| / 1: %.6f-%.6f, phase %.2e-%.2e rad' % (abs(r).min(), abs(r).max(), np.angle(r).min(), np.angle(r).max()))
sys.exit(0 if len(z) == 12 and np.abs(np.angle(r)).max() < 1e-9 and np.abs(abs(r) - 1).max() < 2e-3 else 1)"
# A period of 317.3 steps: windows of 19.8 steps hold three or four frames, each weighted by the
# time it stands for (unweighted means gave D 0.5 % off).
fits_back frac 1e-4 --period 317.3
# K: the disks of these dumps move and spin with a kinetic energy equal to their elastic energy
# (half of it in rotation, I = m R^2 / 2), so the K field is the E field, to the overlaps'
# round-off in the dump's 17 digits (~2e-13; a sphere's I = 2 m R^2 / 5 would put K 10 % low).
for how in mass density; do
  "$py" "$src/tests/synthetic_dump.py" "$tmp/k_$how.dump" 0.05 0.05 --velocities "$how"
  rho=(); [ "$how" = density ] && rho=(--density 1.2732395447351628)  # 4 / pi: m = 1 for R = 1/2
  check "K from the $how: coarse-grain writes it" "$gw" coarse-grain "$tmp/k_$how.dump" --out "$tmp/k_$how" \
    --period-steps 320 --discard-periods 1 --nx 8 --nz 12 "${rho[@]}" 2> /dev/null
  check "K from the $how is the disks' kinetic energy, cell by cell and window by window" "$py" -c "
import sys, netCDF4, numpy as np
d = netCDF4.Dataset('$tmp/k_$how/fields.nc')
E, K = d['E'][:], d['K'][:]
print('max |K - E| / max E: %.3g' % (np.abs(K - E).max() / E.max()))
sys.exit(0 if E.shape == K.shape == (96, 12, 8) and np.abs(K - E).max() < 1e-11 * E.max() else 1)"
done
"$gw" coarse-grain "$tmp/k_density.dump" --out "$tmp/k_none" --period-steps 320 --nx 8 --nz 12 2> "$tmp/k_none.out"
check "without masses K is left out, and the summary says why" grep -q "K left out: the dump has velocities but no mass column" \
  "$tmp/k_none.out"
check "... and the file has no K" "$py" -c "
import sys, netCDF4
v = sorted(netCDF4.Dataset('$tmp/k_none/fields.nc').variables)
print(v); sys.exit(0 if v == ['E', 'F', 'T', 'sxx', 'sxz', 'szz', 'time', 'time_bnds', 'x', 'z'] else 1)"
check_rejects "--density for a dump without velocities" "--density = 1: is for the kinetic energy" \
  "$gw" coarse-grain "$tmp/wave.dump" --out "$tmp/x" --period-steps 320 --density 1
"$py" "$src/tests/synthetic_dump.py" "$tmp/gap.dump" 0.05 0.05 --gap
check_rejects "a frame missing" "frames at steps 1990 and 2000: 10 steps apart where the dump's interval is 5" \
  "$gw" coarse-grain "$tmp/gap.dump" --out "$tmp/gap" --period-steps 320 --nx 8 --nz 12
check_rejects "too few windows per period" "--windows-per-period = 2: must be >= 3" \
  "$gw" coarse-grain "$tmp/wave.dump" --out "$tmp/x" --period-steps 320 --windows-per-period 2
check_rejects "a dump interval longer than a window" "the dump interval of 5 steps is longer than a window" \
  "$gw" coarse-grain "$tmp/wave.dump" --out "$tmp/x" --period-steps 64
check_rejects "a file that is no dump" "expected 'ITEM: TIMESTEP'" \
  "$gw" coarse-grain "$src/tests/data/tiny_run.toml" --out "$tmp/x" --period-steps 320
check_rejects "no wall rows of the types given" "wall rows of types 5 (bottom)" \
  "$gw" coarse-grain "$tmp/wave.dump" --out "$tmp/x" --period-steps 320 --wall-types 5 3
check "nothing written for bad input" test ! -e "$tmp/gap" -a ! -e "$tmp/x"
# The same dump gzipped: the same fields, to the bit.
gzip -c "$tmp/wave.dump" > "$tmp/wave.dump.gz"
"$gw" coarse-grain "$tmp/wave.dump.gz" --out "$tmp/wave_gz" --period-steps 320 --discard-periods 1 --nx 8 --nz 12 2> /dev/null
check "a gzip dump gives the plain one's fields" "$py" -c "
import sys, netCDF4, numpy as np
a, b = netCDF4.Dataset('$tmp/wave.cg/fields.nc'), netCDF4.Dataset('$tmp/wave_gz/fields.nc')
sys.exit(0 if all(np.array_equal(a[f][:], b[f][:]) for f in ('E', 'T', 'F', 'sxx', 'sxz', 'szz', 'time')) else 1)"
head -c 200000 "$tmp/wave.dump.gz" > "$tmp/cut.dump.gz"
check_rejects "a cut gzip dump" "cut.dump.gz" "$gw" coarse-grain "$tmp/cut.dump.gz" --out "$tmp/cut" --period-steps 320
check "... writes nothing" test ! -e "$tmp/cut"
# granwave's own run with a dump of every sample (the tiny case, two periods of 1024 steps, a
# checkpoint each period): coarse-grained on the run's cells and windows, E, T and K are the
# run's own to round-off (the sums run in id order, the run's in slot order) and the windows'
# times are the run's. F and the stress are the springs' only, and differ (the run's have the
# tangential and damping forces).
# (the dump every sampling interval: a frame per sample)
sed 's/^checkpoint_periods = 4/checkpoint_periods = 1\ndump_interval = 4\nsample_interval = 4/' "$src/tests/data/tiny_run.toml" > "$tmp/dump.toml"
"$gw" prepare "$tmp/dump.toml" --out "$tmp/p" --threads 2 > /dev/null 2>&1
"$gw" dem "$tmp/dump.toml" --out "$tmp/d" --packing "$tmp/p/packing.gwp" --steps 2048 --threads 2 > /dev/null 2>&1
check "the run writes its dump in two segments" test -s "$tmp/d/dump/dump_000000000000.lammpstrj.gz" -a \
  -s "$tmp/d/dump/dump_000000001024.lammpstrj.gz"
same_fields() {  # same_fields RUN CG: E, T, K of CG/fields.nc are RUN/fields.nc's to 1e-13
  "$py" -c "
import sys, netCDF4, numpy as np
a, b = netCDF4.Dataset('$1/fields.nc'), netCDF4.Dataset('$2/fields.nc')
ok = a['time'].shape == b['time'].shape == (32,) and np.abs(a['time'][:] - b['time'][:]).max() < 1e-12
for f in 'E', 'T', 'K':
    x, y = a[f][:], b[f][:]
    r = np.abs(x - y).max() / np.abs(x).max()
    print('%s: %.2g' % (f, r), end='  ')
    ok = ok and r < 1e-13
r = np.abs(a['F'][:] - b['F'][:]).max() / np.abs(a['F'][:]).max()
print('F (springs only): %.2g' % r)
sys.exit(0 if ok and r > 1e-3 else 1)"
}
"$gw" coarse-grain "$tmp"/d/dump/*.gz --out "$tmp/cg" --period-steps 1024 --nx 4 --nz 24 --discard-periods 0 --blocks 2 \
  2> "$tmp/cg.err"
check "coarse-grain of the run's dump exits 0" test $? -eq 0
check "coarse-grain of the run's dump gives its E, T, K and window times" same_fields "$tmp/d" "$tmp/cg"
# Interrupted after its first checkpoint and resumed: the segment after it is written again,
# and the dump coarse-grains as the uninterrupted one (no frame twice, none missing).
"$gw" dem "$tmp/dump.toml" --out "$tmp/i" --packing "$tmp/p/packing.gwp" --steps 2048 --threads 2 > /dev/null 2>&1 &
pid=$!
for _ in $(seq 400); do [ -e "$tmp/i/checkpoint.bin" ] && break; sleep 0.05; done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
check "the killed run left a checkpoint" test -e "$tmp/i/checkpoint.bin"
"$gw" dem "$tmp/dump.toml" --out "$tmp/i" --steps 2048 --threads 2 --resume > /dev/null 2>&1
check "the resumed run exits 0" test $? -eq 0
check "no unfinished segment is left" bash -c "! ls '$tmp'/i/dump/*.part 2> /dev/null"
"$gw" coarse-grain "$tmp"/i/dump/*.gz --out "$tmp/icg" --period-steps 1024 --nx 4 --nz 24 --discard-periods 0 --blocks 2 2> /dev/null
check "the resumed run's dump gives its E, T, K" same_fields "$tmp/i" "$tmp/icg"
finish
