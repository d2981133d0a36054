#!/usr/bin/env bash
# granwave vs LAMMPS on the same driven packings (the shared deck in ../shared/anchors/lammps),
# alternating, 1 and 2 threads/ranks, at 10,000 and 40,000 disks; prints particle-steps per
# second and the ratios, and records them in bench/results/dem-vs-lammps-<date>.csv, with a
# summary (LAMMPS' rates, best-against-best and run-by-run ratios) beside it.
# Installs what it needs first (scripts/install-deps.sh --bench: Debian's lammps, MPI). REPS=2
# by default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --bench
deck=${DECK:-../shared/anchors/lammps}
reps=${REPS:-2}
# One-worker runs of both codes on the same CPU (PIN_CPU, default 0; PIN_CPU= for none): this
# VM's two vCPUs differ in speed by up to 30-50 % at times, and unpinned single-thread runs
# landed on either.
pin_cpu=${PIN_CPU-0}
pin1=""
[ -n "$pin_cpu" ] && command -v taskset > /dev/null && pin1="taskset -c $pin_cpu"
cmake --preset release > /dev/null && cmake --build --preset release --target granwave > /dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$deck"/run_driven.in "$deck"/params.in "$work"/ && mkdir -p "$work/data" && cp "$deck"/data/packed_N*.data "$work/data/"
out=bench/results/dem-vs-lammps-$(date +%Y%m%d).csv
[ -e "$out" ] && out=bench/results/dem-vs-lammps-$(date +%Y%m%d-%H%M).csv  # a second run that day
mkdir -p bench/results
{
  echo "# command: bench/dem_vs_lammps.sh (REPS=$reps, one-worker runs pinned: ${pin1:-no}); revision $(git describe --always --dirty)"
  echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem/{print $2}') GiB; LAMMPS $(dpkg-query -W -f='${Version}' lammps 2>/dev/null)"
  echo "code,particles,workers,repeat,steps,wall_seconds,particle_steps_per_second"
} > "$out"
for cfg in "10000 125 5000" "40000 250 2000"; do
  set -- $cfg
  N=$1 L=$2 S=$3
  for w in 1 2; do
    for r in $(seq "$reps"); do
      if [ "$w" -eq 1 ]; then
        (cd "$work" && OMP_NUM_THREADS=1 $pin1 lmp -in run_driven.in -var N $N -var L $L -var nsteps $S -log log.$N.$w.$r -screen none)
      else
        (cd "$work" && OMP_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -np 2 lmp -in run_driven.in -var N $N -var L $L -var nsteps $S -log log.$N.$w.$r -screen none)
      fi
      loop=$(grep -m1 "^Loop time" "$work/log.$N.$w.$r" | awk '{print $4}')
      echo "lammps,$N,$w,$r,$S,$loop,$(awk -v n=$N -v s=$S -v t=$loop 'BEGIN{printf "%.4g", n*s/t}')" >> "$out"
      pin=""; [ "$w" -eq 1 ] && pin=$pin1
      j=$($pin ./build/release/granwave dem bench/lammps_N$N.toml --out "$work/gw" --packing "$work/data/packed_N$N.data" --steps $S --threads $w --json 2>/dev/null)
      t=$(echo "$j" | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['wall_seconds'])")
      echo "granwave,$N,$w,$r,$S,$t,$(awk -v n=$N -v s=$S -v t=$t 'BEGIN{printf "%.4g", n*s/t}')" >> "$out"
    done
  done
done
cat "$out"
# The summary beside the CSV (bench/results/dem-vs-lammps-summary-<stamp>.txt), LAMMPS' own
# rates first: on this shared machine they are the record of how loaded it was.
summary=${out/dem-vs-lammps-/dem-vs-lammps-summary-}
summary=${summary%.csv}.txt
/usr/bin/python3 - "$out" <<'PY' | tee "$summary"
import csv, sys
rows = [r for r in csv.reader(open(sys.argv[1])) if r and r[0] in ("granwave", "lammps")]
best = {}
for code, n, w, rep, s, t, ps in rows:
    k = (code, int(n), int(w)); best[k] = max(best.get(k, 0), float(ps))
print("# " + open(sys.argv[1]).readline().lstrip("# ").strip())
print("LAMMPS particle-steps/s, lowest to highest (the machine's load shows here):")
for n in (10000, 40000):
    for w in (1, 2):
        v = sorted(float(r[6]) for r in rows if r[0] == "lammps" and int(r[1]) == n and int(r[2]) == w)
        if v: print(f"  N={n:6d} workers={w}: {v[0]:.3g} .. {v[-1]:.3g}")
print("best particle-steps/s and ratio granwave / LAMMPS (same workers):")
for n in (10000, 40000):
    for w in (1, 2):
        g, l = best.get(("granwave", n, w)), best.get(("lammps", n, w))
        if g and l: print(f"  N={n:6d} workers={w}: granwave {g:.3g}, LAMMPS {l:.3g}, ratio {g/l:.2f}")
        # Each granwave run against the LAMMPS run just before it (the two saw the same
        # machine): the median of those ratios is steadier than best against best when the
        # machine's speed drifts between repeats.
        pair = {(c, int(r)): float(ps) for c, nn, ww, r, s_, t_, ps in rows if int(nn) == n and int(ww) == w}
        ratios = sorted(pair[("granwave", r)] / pair[("lammps", r)] for (c, r) in pair if c == "lammps" and ("granwave", r) in pair)
        if ratios:
            m = len(ratios)
            med = ratios[m // 2] if m % 2 else 0.5 * (ratios[m // 2 - 1] + ratios[m // 2])
            print(f"  N={n:6d} workers={w}: run-by-run ratios {', '.join(f'{x:.2f}' for x in ratios)}; median {med:.2f}")
    g1, g2 = best.get(("granwave", n, 1)), best.get(("granwave", n, 2))
    if g1 and g2: print(f"  N={n:6d}: granwave 2 threads / 1 thread = {g2/g1:.2f}")
PY
