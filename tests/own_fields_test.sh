#!/usr/bin/env bash
# examples/own_fields.py (seconds): a fields file written by another program than granwave
# (netCDF4 in Python, from particles carrying the exact damped plane wave with known c and D,
# coarse-grained by its cell_means) is analysed and fitted by granwave back to c and D; its
# cell means are the definition's; a file whose k disagrees with its mode is bad input (exit 2);
# its contact search, LAMMPS dump reader and per-disk elastic energy (tests/own_fields_check.py).
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3
ex=$src/examples/own_fields.py

check "the example writes a fields file" "$py" "$ex" --out "$tmp/fields.nc" --c 0.025 --D 0.01 --seed 1
"$gw" analyse "$tmp/fields.nc" --out "$tmp/a" > /dev/null 2> "$tmp/analyse.err"
check "granwave analyse reads it" test $? -eq 0
"$gw" fit "$tmp/a/profile_E.csv" --model plane --json > "$tmp/fit.json" 2> "$tmp/fit.err"
check "granwave fit converges" test $? -eq 0
# The fit's own errors: within 4 of them (seed 1 gives -2.0 and 2.1; six other seeds -2.5..1.4).
check "c and D come back within 4 standard errors" "$py" -c "
import json, sys
j = json.load(open('$tmp/fit.json'))
pc, pd = (j['c'] - 0.025) / j['c_err'], (j['D'] - 0.01) / j['D_err']
print('pulls: c %.2f, D %.2f' % (pc, pd))
sys.exit(0 if abs(pc) < 4 and abs(pd) < 4 and j['c_err'] < 1e-3 * 0.025 and j['D_err'] < 1e-2 * 0.01 else 1)"
check "the profile records its source" grep -q '^# source = own_fields.py' "$tmp/a/profile_E.csv"
# The blocks behind the errors, and the jackknife over them (docs/fit.md, "Block errors").
check "analyse writes the block profiles beside the profile" grep -q '^# block_periods = ' "$tmp/a/profile_E_blocks.csv"
check "fit's jackknife: finite errors over the file's blocks, c and D within 4 of them" "$py" -c "
import json, sys
j = json.load(open('$tmp/fit.json')); b = j['block_errors']
blocks = int([l for l in open('$tmp/a/profile_E.csv') if l.startswith('# blocks = ')][0].split('=')[1])
pc, pd = (j['c'] - 0.025) / b['c_err'], (j['D'] - 0.01) / b['D_err']
print('jackknife pulls: c %.2f, D %.2f over %d blocks' % (pc, pd, b['blocks']))
sys.exit(0 if b['blocks'] == blocks and b['failed'] == 0 and len(b['block_D']) == blocks and abs(pc) < 4 and abs(pd) < 4 else 1)"
check "fit prints the jackknife" grep -q "jackknife over" "$tmp/fit.err"
"$gw" fit "$tmp/a/profile_E.csv" --model plane --no-blocks --json > "$tmp/nob.json" 2> /dev/null
check "--no-blocks: no jackknife" "$py" -c "import json,sys; sys.exit('block_errors' in json.load(open('$tmp/nob.json')))"
"$py" "$ex" --out "$tmp/seed2.nc" --c 0.025 --D 0.01 --seed 2 > /dev/null && "$gw" analyse "$tmp/seed2.nc" --out "$tmp/a2" > /dev/null 2>&1
check_rejects "another run's blocks" "another run's or another field's blocks" \
  "$gw" fit "$tmp/a/profile_E.csv" --blocks "$tmp/a2/profile_E_blocks.csv"
"$gw" fit "$tmp/a/profile_E.csv" "$tmp/a2/profile_E.csv" --model plane --json > "$tmp/joint.json" 2> "$tmp/joint.err"
check "a joint fit of two runs has their jackknife, a block of each left out together" "$py" -c "
import json, sys
j = json.load(open('$tmp/joint.json')); b = j['block_errors']
print('joint jackknife: c +- %.2g, D +- %.2g (fit: %.2g, %.2g)' % (b['c_err'], b['D_err'], j['c_err'], j['D_err']))
sys.exit(0 if b['blocks'] == 8 and b['failed'] == 0 and b['c_err'] > 0 and b['D_err'] > 0 and abs(j['c'] - 0.025) < 4 * b['c_err'] else 1)"
check "and prints it" grep -q "jackknife over 8 blocks of each profile" "$tmp/joint.err"
head -n -3 "$tmp/a/profile_E_blocks.csv" > "$tmp/cut_blocks.csv"
check_rejects "a cut blocks file" "cut_blocks.csv: block = " "$gw" fit "$tmp/a/profile_E.csv" --blocks "$tmp/cut_blocks.csv"
check_rejects "--blocks with two profiles" "--blocks" "$gw" fit "$tmp/a/profile_E.csv" "$tmp/a/profile_K.csv" --blocks "$tmp/a/profile_E_blocks.csv"
# A file that says k = 2 (per d, say) for mode 1: the analysis would read the wrong mode's phase.
"$py" "$ex" --out "$tmp/bad.nc" --k 2.0 --periods 3 --discard-periods 0 > /dev/null
check_rejects "k not 2 pi mode" "attribute k" "$gw" analyse "$tmp/bad.nc" --out "$tmp/bad"
check "nothing written for the bad file" test ! -e "$tmp/bad/profile_E.csv"
check_rejects "the example's bad input" "--D 0.0: must be > 0" "$py" "$ex" --out "$tmp/x.nc" --D 0
check "the example's bad input writes nothing" test ! -e "$tmp/x.nc"
# cell_means on a known configuration: means per cell, x wrapped, z outside left out, empty NaN.
check "cell_means is the mean over the particles whose centre lies in the cell, window_mean over samples" "$py" -c "
import sys, math
sys.path.insert(0, '$src/examples')
import numpy as np
import own_fields
from own_fields import cell_means
x = [0.1, 0.2, 1.3, 0.7, 0.6, 0.6]   # width 1: 1.3 wraps to 0.3; 2 columns
z = [0.1, 0.2, 0.3, 0.9, 1.5, -0.1]  # z in [0, 1): the last two outside; 2 rows
v = [1.0, 2.0, 6.0, 5.0, 100.0, 100.0]
m = cell_means(x, z, v, 2, 2, 1.0, 0.0, 1.0)
ok = m.shape == (2, 2) and m[0, 0] == 3.0 and math.isnan(m[0, 1]) and math.isnan(m[1, 0]) and m[1, 1] == 5.0
w = own_fields.window_mean([m, np.array([[1.0, np.nan], [np.nan, 7.0]])])
ok = ok and w[0, 0] == 2.0 and w[0, 1] == 0.0 and w[1, 0] == 0.0 and w[1, 1] == 6.0  # 0 where never held
print(m, w); sys.exit(0 if ok else 1)"
# write_fields' time: the analysis measures P's phase from it. Exact window means of
# sin(kx) cos(omega t) give P = 1 with the windows' centres, and e^{-i omega delta} when the file
# says the windows were sampled delta later (t = centre + delta, e.g. granwave's si dt / 2).
check "write_fields' t: the profile's phase is measured from it" "$py" -c "
import sys, subprocess, json
sys.path.insert(0, '$src/examples')
import numpy as np
import own_fields
W, periods, nx, nz, delta = 16, 3, 8, 4, 0.05
t0 = np.arange(W * periods) * 2 * np.pi / W
t1, tc = t0 + 2 * np.pi / W, t0 + np.pi / W
x, z = (np.arange(nx) + 0.5) / nx, (np.arange(nz) + 0.5) / nz
mean = np.sinc(1 / W) * np.cos(tc)[:, None, None] * np.sin(2 * np.pi * x)[None, None, :] * np.ones((1, nz, 1))
got = []
for name, t in (('centre', None), ('late', tc + delta)):
    own_fields.write_fields('$tmp/t_%s.nc' % name, x, z, t0, t1, {'E': mean}, 1.0, 1, W, 0, blocks=3, t=t)
    subprocess.run(['$gw', 'analyse', '$tmp/t_%s.nc' % name, '--out', '$tmp/t_%s' % name], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    prof = own_fields.read_profile('$tmp/t_%s/profile_E.csv' % name)[1]
    got.append(prof[:, 1] + 1j * prof[:, 2])
print('centre: P - 1 %.1e; late: P e^{i omega delta} - 1 %.1e' % (abs(got[0] - 1).max(), abs(got[1] * np.exp(1j * delta) - 1).max()))
sys.exit(0 if abs(got[0] - 1).max() < 1e-12 and abs(got[1] * np.exp(1j * delta) - 1).max() < 1e-12 else 1)"
# The particle-level helpers: contacts against a brute-force search, and through a LAMMPS dump
# of a granwave snapshot (the tiny case, 600 steps), each disk's elastic energy against granwave's.
"$gw" prepare "$src/tests/data/tiny_run.toml" --out "$tmp/p" --threads 2 > /dev/null 2>&1
"$gw" dem "$src/tests/data/tiny_run.toml" --out "$tmp/d" --packing "$tmp/p/packing.gwp" --steps 600 --threads 2 \
  > /dev/null 2>&1
snapshots=("$tmp"/d/snapshot_*.vtp)  # one: a quarter period in, whatever the step
check "the tiny case's snapshot" test -s "${snapshots[0]}"
check "contacts, read_lammps_dump and elastic_energy" "$py" "$src/tests/own_fields_check.py" "$src" "$tmp/d" "$tmp"
finish
