#!/usr/bin/env bash
# What each phase of a driven run costs per call, in units of one plain pair-kernel call, from
# `perf record` profiles of `granwave dem` (bench/NOTES.md's method for this noisy machine: the
# shares of one profile compare across runs whose wall times drift by 25 %). Prints, per run,
# the sampling step's extra work (the share kernel over the plain one, the contact sums' pass,
# the sums with kinetic energies over the plain sums, the sampler's cells, binning and per-cell
# means) and the sample's cost in plain steps (kernel, sums, drift), and the share of the
# profile spent waiting; then the medians.
#   bench/phase_costs.sh BINARY [CASE] [PACKING] [THREADS] [STEPS] [REPS]
# Defaults: the shared 40,000-disk LAMMPS packing with bench/lammps_N40000.toml, 2 threads,
# 4,000 steps, 3 runs. Needs perf (Debian: linux-perf) with access to the CPU's counters.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:?usage: bench/phase_costs.sh BINARY [CASE] [PACKING] [THREADS] [STEPS] [REPS]}
case_file=${2:-bench/lammps_N40000.toml}
packing=${3:-../shared/anchors/lammps/data/packed_N40000.data}
threads=${4:-2} steps=${5:-4000} reps=${6:-3}
command -v perf > /dev/null || { echo "bench/phase_costs.sh: perf not found (Debian package linux-perf: bash scripts/install-deps.sh --bench)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for r in $(seq "$reps"); do
  rm -rf "$work/out"
  perf record -q -o "$work/perf.data" "$bin" dem "$case_file" --packing "$packing" --steps "$steps" \
    --threads "$threads" --out "$work/out" > /dev/null 2> "$work/log" || { cat "$work/log" >&2; exit 1; }
  perf report -q -i "$work/perf.data" --no-children --sort symbol 2> /dev/null > "$work/report"
  /usr/bin/python3 - "$work/report" "$work/out" "$steps" <<'PY' | tee -a "$work/rows"
import json, sys, tomllib
report, out, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
with open(out + "/case.resolved.toml", "rb") as f:
    interval = tomllib.load(f)["dem"]["sample_interval"]
share = {}  # percent of the profile's samples per function (its clones summed)
for line in open(report):
    p = line.split()
    if len(p) >= 3 and p[0].endswith("%"):
        name = " ".join(x for x in p[2:] if x != "-").replace("(anonymous namespace)::", "")
        name = name.split("(")[0].split("::")[-1].split(".")[0]  # no arguments, scope or clone suffix
        name = name.removesuffix("_textbook").removesuffix("_clipped")  # the kernel per damping law
        share[name] = share.get(name, 0.0) + float(p[0][:-1])
samples = steps // interval          # sampling steps (the share kernel's calls)
plain = steps - samples              # plain kernel calls
unit = share.get("pair_forces", 0.0) / plain  # one plain kernel call
if unit == 0:
    sys.exit("bench/phase_costs.sh: no pair_forces in the profile (a build without symbols?)")
per = lambda f, calls: share.get(f, 0.0) / calls / unit
kernel = per("pair_forces_shares", samples) - 1.0
sums_plain = per("sum_and_kick_half", plain)
sums = per("sum_and_kick_kin", samples) - sums_plain
csum = per("contact_sum_range", samples) + per("ring_sums", samples)
cells, binning = per("disk_cells", samples), per("bin_disks", samples)
means = per("sample", samples)  # the sampler's region body: the per-cell pass (and its barrier)
extra = kernel + sums + csum + cells + binning + means
step = 1.0 + sums_plain + per("drift_range", steps)  # a plain step: kernel, sums, drift
# libgomp (no symbols: its addresses), the spinning barriers' yields and the kernel entries they make
wait = sum(v for k, v in share.items() if k.startswith("0x") or k in ("pvm_irq_enable", "__sched_yield"))
region = share.get("forces_and_kick", 0.0)  # the force region's own body: mostly its barriers' spinning
j = json.load(open(out + "/dem.json"))
print(f"run {j['particle_steps_per_second']:.3g} particle-steps/s: sample extra {extra:.2f} kernel calls = "
      f"share kernel {kernel:.2f} + contact sums {csum:.2f} + sums {sums:.2f} + cells {cells:.2f} + "
      f"binning {binning:.2f} + cell means {means:.2f}; plain step {step:.2f}; sample / plain step "
      f"{extra / step:.2f}; waiting {wait:.1f} % of the samples (libgomp, yields), the force region's "
      f"own body {region:.1f} %")
PY
done
/usr/bin/python3 - "$work/rows" <<'PY'
import re, statistics, sys
rows = [l for l in open(sys.argv[1]) if l.startswith("run ")]
keys = ["share kernel", "contact sums", "sums", "cells", "binning", "cell means", "sample / plain step"]
med = {k: statistics.median(float(re.search(r"[=+;] " + re.escape(k) + r" ([0-9.]+)", r).group(1)) for r in rows) for k in keys}
print("medians over %d runs: " % len(rows) + ", ".join(f"{k} {v:.2f}" for k, v in med.items()))
PY
