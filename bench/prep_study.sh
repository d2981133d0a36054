#!/usr/bin/env bash
# What a preparation protocol does to a case's packing, told from what the seed does
# (bench/results/letter-fig3-runs/README.md, "Preparation protocols against seeds"): the case prepared under each of
# several protocols (compression speed and relaxation threshold) for each of several seeds
# (system.seed: each its own random start): the packing's pressure and contact number, and with
# DRIVE=1 also c and D of the case's driven run on each packing (`granwave run --packing`, the
# preferred E fit). Writes bench/results/<folder>-<case>-prep-study-<stamp>/ with each variant's
# case file and its preparation's JSON (and with DRIVE=1 its run's log, run.json and fit.json),
# and table.md: per protocol the steps, wall time, per-seed pressures, their mean ± sd and the
# contact number (and the per-seed c and D); then each protocol's means against the first's,
# unpaired (Welch's t) and paired by seed.
#   bench/prep_study.sh [CASE] [SEEDS] [PROTOCOLS]
#       PROTOCOLS: words SPEED:RELAX_KE (preparation.compression_speed_d, preparation.relax_ke)
#       defaults: cases/letter/fig3.toml, "1 2 3 4", "0.5:1e-5 1.0:1e-3 1.0:1e-5"; THREADS=2;
#       DRIVE=1 to drive each packing too;
#       GRANWAVE=path/to/granwave to use that binary instead of building build/release's;
#       RESULTS_DIR=dir to write the study's folder there instead of bench/results
# fig3 with the defaults takes about 30 minutes on two cores (with DRIVE=1 another ~4 minutes
# per packing); cases/quick.toml about one.
set -euo pipefail
script=bench/prep_study.sh
source "$(dirname "$0")/study_lib.sh"
study_paths "${1:-}"  # and to the checkout
case_file=${case_arg:-cases/letter/fig3.toml}
seeds=${2:-1 2 3 4}
protocols=${3:-0.5:1e-5 1.0:1e-3 1.0:1e-5}
threads=${THREADS:-2}
drive=${DRIVE:-0}
[ "$drive" = 0 ] || [ "$drive" = 1 ] || { echo "$script: DRIVE=$drive: must be 0 or 1" >&2; exit 2; }
[ -f "$case_file" ] || { echo "$script: no case file $case_file" >&2; exit 2; }
for s in $seeds; do
  [[ $s =~ ^[0-9]+$ ]] || { echo "$script: '$s' in SEEDS: must be a non-negative integer" >&2; exit 2; }
done
for p in $protocols; do
  [[ $p == *:* ]] && study_positive "${p%%:*}" && study_positive "${p#*:}" ||
    { echo "$script: '$p' in PROTOCOLS: must be SPEED:RELAX_KE, two positive numbers (e.g. 0.5:1e-5)" >&2; exit 2; }
done
[ "$(wc -w <<< "$seeds")" -ge 2 ] || { echo "$script: SEEDS '$seeds': at least two, to tell a protocol from a seed" >&2; exit 2; }
for list in "SEEDS:$seeds" "PROTOCOLS:$protocols"; do  # a repeat would overwrite its files
  again=$(tr -s ' ' '\n' <<< "${list#*:}" | sort | uniq -d | head -1)
  [ -z "$again" ] || { echo "$script: '$again' twice in ${list%%:*}" >&2; exit 2; }
done
study_start "$case_file" prep-study
echo "# $script $case_file \"$seeds\" \"$protocols\"; THREADS=$threads DRIVE=$drive; revision $rev" > "$dest.part/study.txt"
for p in $protocols; do
  v=${p/:/-}
  set_key "$resolved" preparation compression_speed_d "${p%%:*}" > "$work/a.toml" &&
    set_key "$work/a.toml" preparation relax_ke "${p#*:}" > "$work/b.toml" ||
    { echo "$script: $case_file resolved has no preparation.compression_speed_d or relax_ke" >&2; exit 1; }
  for s in $seeds; do
    set_key "$work/b.toml" system seed "$s" > "$dest.part/$v-seed$s.toml" ||
      { echo "$script: $case_file resolved has no system.seed" >&2; exit 1; }
    echo "$script: compression ${p%%:*} d/tau, relax_ke ${p#*:}, seed $s: preparing" >&2
    study_prepare "$v-seed$s" "$work/p"
    if [ "$drive" = 1 ]; then
      echo "$script: compression ${p%%:*} d/tau, relax_ke ${p#*:}, seed $s: driving" >&2
      study_drive "$v-seed$s" "$work/p/packing.gwp" "its preparation's"
    fi
    rm -rf "$work/p"
  done
done
/usr/bin/python3 - "$dest.part" "$seeds" "$protocols" "$drive" > "$dest.part/table.md" <<'PY'
import json, math, os, statistics, sys
d, seeds, protocols, drive = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4] == "1"
stem = lambda p, s: os.path.join(d, f"{p.replace(':', '-')}-seed{s}")
runs = {p: [json.load(open(stem(p, s) + ".prepare.json")) for s in seeds] for p in protocols}
values = {p: {"pressure": [r["pressure"] for r in runs[p]]} for p in protocols}  # per quantity, per seed
if drive:
    for p in protocols:
        fits = []
        for s in seeds:
            e = json.load(open(stem(p, s) + ".fit.json"))["E"]
            fits.append(e[e["preferred"]])
        values[p]["c"] = [f["c"] for f in fits]
        values[p]["D"] = [f["D"] for f in fits]
mean, sd = statistics.mean, statistics.stdev
name = lambda p: p.replace(":", " d/τ, relax_ke ")
print("| compression [d/τ] | relax_ke | steps (compression + relaxation), mean | wall s, mean | "
      + " | ".join(f"pressure, seed {s}" for s in seeds) + " | pressure mean ± sd [m g/d] | contacts/disk, mean |")
print("|---" * (6 + len(seeds)) + "|")
for p in protocols:
    r, v = runs[p], values[p]["pressure"]
    print(f"| {p.split(':')[0]} | {p.split(':')[1]} | {mean([x['compression_steps'] for x in r]):,.0f} + "
          f"{mean([x['relaxation_steps'] for x in r]):,.0f} | {mean([x['wall_seconds'] for x in r]):.1f} | "
          + " | ".join(f"{x:.3f}" for x in v) + f" | {mean(v):.3f} ± {sd(v):.3f} | "
          f"{mean([x['mean_contacts'] for x in r]):.4f} |")
if drive:
    print()
    print("The driven runs (the case's drive on each packing), the preferred E fit:")
    print()
    print("| protocol | " + " | ".join(f"c, D, seed {s}" for s in seeds) + " | c mean ± sd | D mean ± sd |")
    print("|---" * (3 + len(seeds)) + "|")
    for p in protocols:
        c, D = values[p]["c"], values[p]["D"]
        print(f"| {name(p)} | " + " | ".join(f"{a:.5f}, {b:.5f}" for a, b in zip(c, D))
              + f" | {mean(c):.5f} ± {sd(c):.5f} | {mean(D):.5f} ± {sd(D):.5f} |")
base = protocols[0]
if len(protocols) > 1:
    print()
    print(f"Against {name(base)} (n = {len(seeds)} seeds each): each mean's difference, unpaired (Welch's t, "
          "its degrees of freedom) and paired by seed (mean ± standard error, t).")
    print()
    print("| protocol | quantity | Δ mean | Δ / base mean | Welch t (dof) | paired Δ ± se | paired t |")
    print("|---|---|---|---|---|---|---|")
    digits = {"pressure": 3, "c": 6, "D": 6}
    t = lambda x, s: f"{x / s:.2f}" if s > 0 else "n/a"
    for p in protocols[1:]:
        for q, n in digits.items():
            if q not in values[p]: continue
            a, b = values[base][q], values[p][q]
            va, vb = statistics.variance(a) / len(a), statistics.variance(b) / len(b)
            diff, se = mean(b) - mean(a), math.sqrt(va + vb)
            dof = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1)) if va + vb > 0 else float("nan")
            pd = [y - x for x, y in zip(a, b)]
            pse = sd(pd) / math.sqrt(len(pd))
            print(f"| {name(p)} | {q} | {diff:+.{n}f} | {diff / mean(a):+.1%} | {t(diff, se)} ({dof:.1f}) | "
                  f"{mean(pd):+.{n}f} ± {pse:.{n}f} | {t(mean(pd), pse)} |")
PY
study_finish
