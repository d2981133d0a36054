#!/usr/bin/env bash
# granwave vs LAMMPS on the same driven packings (the shared deck in ../shared/anchors/lammps),
# alternating, 1 and 2 threads/ranks, at 10,000 and 40,000 disks; prints particle-steps per
# second and the ratios, and records them in bench/results/dem-vs-lammps-<date>.csv, with a
# summary (LAMMPS' rates, best-against-best and run-by-run ratios) beside it. The runs are
# Google Benchmark's (build/release/bench/bench_vs_lammps, whose JSON is kept as
# bench/results/dem-vs-lammps-<date>.json); this script builds it, runs it and tabulates.
# Installs what it needs first (scripts/install-deps.sh --bench: Debian's lammps, MPI). REPS=2
# by default.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh --bench
deck=${DECK:-../shared/anchors/lammps}
reps=${REPS:-2}
# One-worker runs of both codes on the same CPU (PIN_CPU, default 0; PIN_CPU= for none): this
# VM's two vCPUs differ in speed by up to 30-50 % at times, and unpinned single-thread runs
# landed on either. Each one-worker repeat also runs granwave on another CPU (OTHER_CPU,
# default the program's choice: the first other CPU it may run on; OTHER_CPU=-1 for none),
# so that two threads can be set against both CPUs' one-thread rates; and each two-thread
# granwave run is followed by two one-thread runs at once, one on each CPU ("granwave_pair",
# their rates added): the same moment's machine with no synchronisation, though with two
# working sets in the shared cache where two threads have one, so two threads can pass it.
# bench/vcpu_probe, before and after the runs, records what each CPU does alone and with the
# other busy (bench/results/dem-vs-lammps-vcpus-<stamp>.txt).
pin_cpu=${PIN_CPU-0}
other_cpu=${OTHER_CPU-}
pin1=""
[ -n "$pin_cpu" ] && command -v taskset > /dev/null && pin1="taskset -c $pin_cpu"
cmake --preset release > /dev/null && cmake --build --preset release --target granwave bench_vs_lammps vcpu_probe > /dev/null
out=bench/results/dem-vs-lammps-$(date +%Y%m%d).csv
[ -e "$out" ] && out=bench/results/dem-vs-lammps-$(date +%Y%m%d-%H%M).csv  # a second run that day
mkdir -p bench/results
# The runs themselves: Google Benchmark (bench/bench_vs_lammps.cpp), whole runs of each code
# as a process of its own, alternating (for each size and worker count, each repeat a LAMMPS
# run and then a granwave run); its JSON beside the CSV, which is made from it.
gbjson=${out%.csv}.json
# The machine's state before and after: each CPU's arithmetic, cache and memory rates alone and
# with the other busy (bench/vcpu_probe.cpp), in bench/results/dem-vs-lammps-vcpus-<stamp>.txt.
vcpus=${out/dem-vs-lammps-/dem-vs-lammps-vcpus-}
vcpus=${vcpus%.csv}.txt
probe() {
  echo "# $1 ($(date +%H:%M:%S)), build/release/bench/vcpu_probe: rates in units of 1e9 per second"
  ./build/release/bench/vcpu_probe
}
done=0  # until the CSV is in place, a failed or interrupted run leaves none of its files behind
trap '[ "$done" = 1 ] || rm -f "$gbjson" "$out.part" "$vcpus"; rm -f "$vcpus.part"' EXIT
probe "before the runs" > "$vcpus.part"
# Waited for (bench/waited.sh), so that a signal to the script stops the benchmark and the
# LAMMPS or granwave run it has started too (they would run on, orphaned, for minutes).
source bench/waited.sh
waited ./build/release/bench/bench_vs_lammps --reps "$reps" --deck "$deck" --pin-cpu "${pin_cpu:--1}" \
  ${other_cpu:+--other-cpu "$other_cpu"} --benchmark_out="$gbjson" --benchmark_out_format=json
other=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["context"].get("granwave_other_cpu_runs_pinned", "none"))' "$gbjson")
{
  echo "# command: bench/dem_vs_lammps.sh (REPS=$reps, one-worker runs pinned: ${pin1:-no}; granwave's one-thread runs also on: $other (granwave_other_cpu); Google Benchmark bench_vs_lammps, $gbjson); revision $(git describe --always --dirty)"
  echo "# machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(free -g | awk '/Mem/{print $2}') GiB; LAMMPS $(dpkg-query -W -f='${Version}' lammps 2>/dev/null)"
  echo "code,particles,workers,repeat,steps,wall_seconds,particle_steps_per_second"
  /usr/bin/python3 - "$gbjson" <<'PY'
import json, sys
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    if b.get("error_occurred"):
        sys.exit(f"bench_vs_lammps: {b['name']}: {b.get('error_message')}")
    code, n, w, r = (f.split(":")[-1] for f in b["run_name"].split("/")[:4])
    print(f"{code},{n},{w},{r},{int(b['steps'])},{b['real_time']:.9g},{b['particle_steps_per_s']:.4g}")
PY
} > "$out.part"
probe "after the runs" >> "$vcpus.part"
mv "$vcpus.part" "$vcpus"
mv "$out.part" "$out" && done=1
cat "$out"
# The summary beside the CSV (bench/results/dem-vs-lammps-summary-<stamp>.txt), LAMMPS' own
# rates first: on this shared machine they are the record of how loaded it was.
summary=${out/dem-vs-lammps-/dem-vs-lammps-summary-}
summary=${summary%.csv}.txt
/usr/bin/python3 - "$out" <<'PY' | tee "$summary"
import os, sys
sys.path.insert(0, os.path.join(os.getcwd(), "bench"))
import speed_table as st  # the table's own reading and ratios (bench/speed_table.py)
_, rows = st.read(sys.argv[1])
runs = lambda v: ", ".join(f"{x:.2f}" for x in v)
print("# " + open(sys.argv[1]).readline().lstrip("# ").strip())
print("LAMMPS particle-steps/s, lowest to highest (the machine's load shows here):")
for n in (10000, 40000):
    for w in (1, 2):
        v = sorted(st.rates(rows, "lammps", n, w).values())
        if v: print(f"  N={n:6d} workers={w}: {v[0]:.3g} .. {v[-1]:.3g}")
print("best particle-steps/s and ratio granwave / LAMMPS (same workers):")
for n in (10000, 40000):
    for w in (1, 2):
        g, l = st.best(rows, "granwave", n, w), st.best(rows, "lammps", n, w)
        if g and l: print(f"  N={n:6d} workers={w}: granwave {g:.3g}, LAMMPS {l:.3g}, ratio {g/l:.2f}")
        # Each granwave run against the LAMMPS run just before it (the two saw the same
        # machine): the median of those ratios is steadier than best against best when the
        # machine's speed drifts between repeats.
        r = st.ratios(rows, n, w)
        if r: print(f"  N={n:6d} workers={w}: run-by-run ratios {runs(r)}; median {st.median(r):.2f}")
    g1, g2 = st.best(rows, "granwave", n, 1), st.best(rows, "granwave", n, 2)
    if g1 and g2: print(f"  N={n:6d}: granwave 2 threads / 1 thread = {g2/g1:.2f}")
    # Two threads against the two CPUs' one-thread rates added (repeat by repeat): the code's
    # parallel efficiency, whatever the CPUs' difference; 2 threads / 1 thread is twice it
    # only when the CPUs are equally fast.
    one, other = st.rates(rows, "granwave", n, 1), st.rates(rows, "granwave_other_cpu", n, 1)
    if other:
        print(f"  N={n:6d}: granwave 1 thread on the pinned CPU {min(one.values()):.3g} .. {max(one.values()):.3g}, "
              f"on the other {min(other.values()):.3g} .. {max(other.values()):.3g}")
        eff = st.efficiencies(rows, n)
        if eff: print(f"  N={n:6d}: granwave 2 threads / (1 thread on each CPU), run by run {runs(eff)}; median {st.median(eff):.2f}")
    # Two threads against two one-thread runs at once right after (one on each CPU, their rates
    # added): the same moment's machine, with no synchronisation, but with two working sets in
    # the shared cache where two threads have one (bench/NOTES.md, "What the two vCPUs are").
    pair, a = st.rates(rows, "granwave_pair", n, 2), st.at_once_ratios(rows, n)
    if a:
        print(f"  N={n:6d}: granwave 2 threads / two 1-thread runs at once (their rates added {min(pair.values()):.3g} .. "
              f"{max(pair.values()):.3g}), run by run {runs(a)}; median {st.median(a):.2f}")
PY
{ echo "each CPU alone and with the other busy ($vcpus):"; cat "$vcpus"; } | tee -a "$summary"
# The tables of bench/results/dem-vs-lammps/README.md (every run), docs/results.md (the last)
# and the README (the last four) are made from the
# CSVs (bench/speed_table.py; a test checks they are current).
python3 bench/speed_table.py --update bench/results/dem-vs-lammps/README.md &&
  python3 bench/speed_table.py --last 1 --update docs/results.md && python3 bench/speed_table.py --last 4 --update README.md &&
  echo "updated the speed tables (a note for the run: bench/results/dem-vs-lammps-notes.tsv)"
