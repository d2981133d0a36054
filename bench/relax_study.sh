#!/usr/bin/env bash
# What a case's relaxation threshold does to its packing and its fits (bench/results/
# letter-fig3-runs/README.md, "The relaxation threshold alone"): the case prepared with preparation.relax_ke at each of several
# thresholds (the same compression; the relaxation checks the kinetic energy every 1,000 steps
# of one deterministic trajectory, so the packings are that trajectory stopped at several
# instants), then each packing driven with several Verlet skins (dem.skin_d: round-off
# realisations of the same driven run). Writes
# bench/results/<folder>-<case>-relax-study-<stamp>/ with each variant's case file, the
# preparation's JSON, each driven run's log, run.json and fit.json, and table.md: per threshold
# the relaxation steps, pressure and contacts, and c and D of the preferred E fit per skin
# with their mean and standard deviation.
#   bench/relax_study.sh [CASE] [THRESHOLDS] [SKINS]
#       defaults: cases/letter/fig3.toml, "1e-3 1e-4 1e-5 1e-6", "0.25 0.4 0.5"; THREADS=2;
#       GRANWAVE=path/to/granwave to use that binary instead of building build/release's;
#       RESULTS_DIR=dir to write the study's folder there instead of bench/results
# fig3 with the defaults takes about an hour on two cores; cases/quick.toml a few minutes.
set -euo pipefail
script=bench/relax_study.sh
source "$(dirname "$0")/study_lib.sh"
study_paths "${1:-}"  # and to the checkout
case_file=${case_arg:-cases/letter/fig3.toml}
thresholds=${2:-1e-3 1e-4 1e-5 1e-6}
skins=${3:-0.25 0.4 0.5}
threads=${THREADS:-2}
[ -f "$case_file" ] || { echo "bench/relax_study.sh: no case file $case_file" >&2; exit 2; }
for v in $thresholds $skins; do
  study_positive "$v" ||
    { echo "bench/relax_study.sh: '$v' in THRESHOLDS or SKINS: must be a positive number" >&2; exit 2; }
done
study_start "$case_file" relax-study
for t in $thresholds; do
  set_key "$resolved" preparation relax_ke "$t" > "$dest.part/relax$t.toml" ||
    { echo "bench/relax_study.sh: $case_file resolved has no preparation.relax_ke" >&2; exit 1; }
  echo "bench/relax_study.sh: relax_ke = $t: preparing" >&2
  study_prepare "relax$t" "$work/p$t"
  for s in $skins; do
    v=relax$t-skin$s
    set_key "$dest.part/relax$t.toml" dem skin_d "$s" > "$dest.part/$v.toml" ||
      { echo "bench/relax_study.sh: $case_file resolved has no dem.skin_d" >&2; exit 1; }
    echo "bench/relax_study.sh: relax_ke = $t, skin $s d: driving" >&2
    study_drive "$v" "$work/p$t/packing.gwp" "relax$t's"
  done
done
/usr/bin/python3 - "$dest.part" "$thresholds" "$skins" > "$dest.part/table.md" <<'PY'
import json, os, statistics, sys
d, thresholds, skins = sys.argv[1], sys.argv[2].split(), sys.argv[3].split()
print("| relax_ke | relaxation steps | pressure [m g/d] | contacts/disk | "
      + " | ".join(f"c, D at skin {s} d" for s in skins) + " | c mean ± sd | D mean ± sd |")
print("|---" * (6 + len(skins)) + "|")
for t in thresholds:
    p = json.load(open(os.path.join(d, f"relax{t}.prepare.json")))
    cd = []
    for s in skins:
        e = json.load(open(os.path.join(d, f"relax{t}-skin{s}.fit.json")))["E"]
        f = e[e["preferred"]]
        cd.append((f["c"], f["D"]))
    sd = lambda v: statistics.stdev(v) if len(v) > 1 else float("nan")
    c, D = [a for a, _ in cd], [b for _, b in cd]
    print(f"| {t} | {p['relaxation_steps']:,} | {p['pressure']:.3f} | {p['mean_contacts']:.4f} | "
          + " | ".join(f"{a:.5f}, {b:.5f}" for a, b in cd)
          + f" | {statistics.mean(c):.5f} ± {sd(c):.5f} | {statistics.mean(D):.5f} ± {sd(D):.5f} |")
PY
study_finish
