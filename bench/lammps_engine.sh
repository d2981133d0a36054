#!/usr/bin/env bash
# The LAMMPS engine (dem.engine = "lammps") beside granwave's own, on one packing and on that
# packing repeated four times across x (4N disks, a strip 4L wide: LAMMPS' replicate for a
# strip with walls), each driven STEPS steps by the case CASE (its textbook law, dt and drive):
# whole-run particle-steps per second, wall time and peak memory per process at 1 and 2
# threads (own) and 1 and 2 MPI ranks (LAMMPS, its per-rank allocation from its log), and for
# the N-disk packing the whole strip's E, K, szz and F per window of each run against the own
# engine's on one thread. Records: bench/results/lammps-engine-<stamp>/ (table.md, the logs).
#   bench/lammps_engine.sh PACKING CASE [STEPS]    (PACKING: .gwp or LAMMPS data; STEPS 3072)
# Needs the release build with the LAMMPS engine (liblammps-dev) and mpiexec.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
packing=$(realpath "$1")
case_file=$(realpath "$2")
steps=${3:-3072}
gw=$here/build/release/granwave
py=/usr/bin/python3
stamp=$(date -u +%Y%m%d-%H%M)
dest=$here/bench/results/lammps-engine-$stamp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$dest.part"
rev=$(git -C "$here" rev-parse --short HEAD)
# run NAME PACKING CASE ENGINE RANKS THREADS: one driven run, its time and memory in NAME.time
run() {
  local name=$1 pk=$2 cs=$3 engine=$4 ranks=$5 threads=$6 launch=()
  [ "$ranks" -gt 1 ] && launch=(mpiexec --allow-run-as-root -n "$ranks")
  echo "$name: $engine, $ranks rank(s), $threads thread(s)"
  /usr/bin/time -f "%e %M" -o "$work/$name.time" "${launch[@]}" "$gw" dem "$cs" --out "$work/$name" --packing "$pk" \
    --steps "$steps" --engine "$engine" --threads "$threads" > /dev/null 2> "$dest.part/$name.err"
  [ -e "$work/$name/lammps/log.lammps" ] && cp "$work/$name/lammps/log.lammps" "$dest.part/$name.log.lammps"
  cp "$work/$name/dem.json" "$dest.part/$name.dem.json"
}
run own1_N "$packing" "$case_file" granwave 1 1
run own2_N "$packing" "$case_file" granwave 1 2
run lmp1_N "$packing" "$case_file" lammps 1 1
run lmp2_N "$packing" "$case_file" lammps 2 1
# 4N: the LAMMPS engine's data file of the packing, repeated across x (ids and x shifted).
$py - "$work/lmp1_N/lammps/packing.data" "$work/rep.data" "$case_file" "$work/rep.toml" <<'PY'
import re, sys
src, dst, case, case_out = sys.argv[1:5]
lines = open(src).read().split("\n")
L = None
for l in lines:
    if l.endswith("xlo xhi"):
        lo, hi = map(float, l.split()[:2]); L = hi - lo
out, section, n = [], None, 0
atoms, vels = [], []
for l in lines:
    s = l.split()
    if l.strip() in ("Atoms # sphere", "Atoms"): section = "atoms"; continue
    if l.strip() == "Velocities": section = "vel"; continue
    if section == "atoms" and len(s) >= 7: atoms.append(s); continue
    if section == "vel" and len(s) >= 4: vels.append(s); continue
n = len(atoms)
head = []
for l in lines:
    if l.strip().startswith("Atoms"): break
    if l.endswith(" atoms"): l = "%d atoms" % (4 * n)
    if l.endswith("xlo xhi"): l = "%r %r xlo xhi" % (lo, lo + 4 * L)
    head.append(l)
with open(dst, "w") as f:
    f.write("\n".join(head) + "\nAtoms # sphere\n\n")
    for k in range(4):
        for a in atoms:
            b = list(a); b[0] = str(int(a[0]) + k * n); b[4] = repr(float(a[4]) + k * L)
            f.write(" ".join(b) + "\n")
    if vels:
        f.write("\nVelocities\n\n")
        for k in range(4):
            for v in vels:
                w = list(v); w[0] = str(int(v[0]) + k * n)
                f.write(" ".join(w) + "\n")
text = open(case).read()
mobile = sum(1 for a in atoms if a[1] == "1")
text = re.sub(r"(?m)^particles = .*$", "particles = %d" % (4 * mobile), text)
text = re.sub(r"(?m)^width_d = .*$", "width_d = %r" % (4 * L), text)
open(case_out, "w").write(text)
PY
run own1_4N "$work/rep.data" "$work/rep.toml" granwave 1 1
run own2_4N "$work/rep.data" "$work/rep.toml" granwave 1 2
run lmp1_4N "$work/rep.data" "$work/rep.toml" lammps 1 1
run lmp2_4N "$work/rep.data" "$work/rep.toml" lammps 2 1
$py - "$work" "$dest.part" "$steps" "$rev" "$packing" "$case_file" > "$dest.part/table.md" <<'PY'
import json, os, re, sys
import netCDF4, numpy as np
work, dest, steps, rev, packing, case = sys.argv[1:7]
print("# The LAMMPS engine beside the own engine (bench/lammps_engine.sh)\n")
print(f"granwave {rev}; packing `{os.path.basename(packing)}` and four copies of it across x; case "
      f"`{os.path.basename(case)}`; {steps} steps each; this machine (2 cores), one run at a time.\n")
print("| run | disks | engine | ranks x threads | particle-steps/s | wall [s] | peak RSS per process [MB] | LAMMPS per-rank memory [MB] |")
print("|---|---|---|---|---|---|---|---|")
for n in ("N", "4N"):
    for name, eng, rt in (("own1", "granwave", "1 x 1"), ("own2", "granwave", "1 x 2"), ("lmp1", "lammps", "1 x 1"), ("lmp2", "lammps", "2 x 1")):
        tag = f"{name}_{n}"
        d = json.load(open(f"{dest}/{tag}.dem.json"))
        wall, rss = open(f"{work}/{tag}.time").read().split()[:2]
        mem = ""
        log = f"{dest}/{tag}.log.lammps"
        if os.path.exists(log):
            m = re.findall(r"Per MPI rank memory allocation \(min/avg/max\) = ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+)", open(log).read())
            mem = m[-1][2] if m else ""
        print(f"| {tag} | {d['particles']} | {eng} | {rt} | {d['particle_steps_per_second']:.3g} | {float(wall):.1f} | {int(rss) / 1024:.0f} | {mem} |")
print("\nThe whole strip's cell means per window against the own engine on one thread (N disks): "
      "the largest |other / own - 1| over the windows.\n")
print("| run | E | K | szz | F |")
print("|---|---|---|---|---|")
ref = netCDF4.Dataset(f"{work}/own1_N/fields.nc")
for tag in ("own2_N", "lmp1_N", "lmp2_N"):
    o = netCDF4.Dataset(f"{work}/{tag}/fields.nc")
    row = []
    for f in ("E", "K", "szz", "F"):
        a, b = ref[f][:].mean(axis=(1, 2)), o[f][:].mean(axis=(1, 2))
        row.append("%.2g" % np.abs(b / a - 1).max())
    print(f"| {tag} | " + " | ".join(row) + " |")
l1, l2 = netCDF4.Dataset(f"{work}/lmp1_N/fields.nc"), netCDF4.Dataset(f"{work}/lmp2_N/fields.nc")
r = max(float(np.abs(l2[f][:] - l1[f][:]).max() / np.abs(l1[f][:]).max()) for f in ("E", "K", "szz"))
print(f"\nLAMMPS on 2 ranks against 1, cell by cell and window by window (E, K, szz): {r:.2g}.")
PY
mv "$dest.part" "$dest"
echo "wrote $dest/table.md"
cat "$dest/table.md"
