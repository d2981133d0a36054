#!/usr/bin/env bash
# LAMMPS and granwave on the same driven packing, compared where the study looks: the elastic
# energy's dominant-mode profile P(z), and c and D where it fits a decaying wave. LAMMPS runs
# the shared deck (../shared/anchors/lammps: its N-disk packing, its law and drive, lambda = L,
# f = F / tau: 0.3 by default, 0.74193 is the letter's 30 Hz at d = 6 mm), with its dump made
# exact (`dump_modify ... format float %.17g`: the deck's default 6 digits would lose the
# overlaps) every DUMP steps; granwave coarse-grain coarse-grains the dump on granwave's
# grid and windows; granwave drives the same packing with the deck's law
# (bench/lammps_N<N>.toml, its frequency set to F) once per Verlet skin in GW_SKINS (0.5 and
# 0.4 d): round-off realisations, whose differences are the scale any two runs of this chaotic
# system differ by; LAMMPS runs on each number of ranks in RANKS and with each neighbour skin in
# LAMMPS_SKINS (the deck's 0.2 d), realisations of its own (the decomposition and the list's
# rebuild steps change the order of its force sums).
# `granwave analyse` makes each profile, and table.md sets each pair against their block
# errors (chi^2 per degree of freedom of the difference, and |P| next to the driven wall),
# and gives each profile's two-wave c and D (`granwave fit`) where it has them: at the deck's
# 0.3 / tau the profile does not fit a decaying wave, so there the profiles themselves are
# compared.
#   bench/lammps_profiles.sh [PERIODS] [DISCARD]     defaults 30 and 10
#       N=10000 or 40000 (the deck's packings), F=0.3 (the drive's frequency in 1/tau),
#       RANKS="2 1" (LAMMPS runs), LAMMPS_SKINS="0.2" (its `neighbor` skin in d, each run on
#       every RANKS), GW_SKINS="0.5 0.4" (granwave's dem.skin_d, the first is the grid's and
#       omega's source), DUMP=148 (steps between LAMMPS frames: two or three per window at
#       F = 0.3; at 0.74193, 60)
# Writes bench/results/lammps-profiles-<stamp>/ (table.md, the profiles and fits, the LAMMPS
# logs, the granwave summaries); with the defaults about 7 minutes on two cores (LAMMPS ~105 s
# on two ranks, ~190 s on one; each dump ~0.7 GB while it lasts).
# Needs LAMMPS and MPI: bash scripts/install-deps.sh --bench.
set -euo pipefail
cd "$(dirname "$0")/.."
periods=${1:-30}
discard=${2:-10}
every=${DUMP:-148}
n=${N:-10000}
f=${F:-0.3}
ranks_list=${RANKS:-2 1}
lammps_skins=${LAMMPS_SKINS:-0.2}
gw_skins=${GW_SKINS:-0.5 0.4}
for v in "$periods" "$every" $ranks_list; do
  [[ $v =~ ^[1-9][0-9]*$ ]] ||
    { echo "bench/lammps_profiles.sh: '$v' (PERIODS, DUMP, RANKS): must be a whole number > 0" >&2; exit 2; }
done
[[ $discard =~ ^[0-9]+$ ]] || { echo "bench/lammps_profiles.sh: DISCARD '$discard': must be a whole number" >&2; exit 2; }
case $n in 10000) width=125 ;; 40000) width=250 ;; *) echo "bench/lammps_profiles.sh: N=$n: the deck has packings of 10000 and 40000 disks" >&2; exit 2 ;; esac
[[ $f =~ ^[0-9]*\.?[0-9]+$ ]] && awk -v v="$f" 'BEGIN { exit !(v > 0) }' ||
  { echo "bench/lammps_profiles.sh: F=$f: must be a positive number (the drive's frequency in 1/tau)" >&2; exit 2; }
for v in $lammps_skins $gw_skins; do
  [[ $v =~ ^[0-9]*\.?[0-9]+$ ]] && awk -v v="$v" 'BEGIN { exit !(v > 0 && v < 1) }' ||
    { echo "bench/lammps_profiles.sh: skin '$v' (LAMMPS_SKINS, GW_SKINS): must be a number in (0, 1) [d]" >&2; exit 2; }
done
[ -n "$gw_skins" ] && [ -n "$lammps_skins" ] && [ -n "$ranks_list" ] ||
  { echo "bench/lammps_profiles.sh: RANKS, LAMMPS_SKINS and GW_SKINS must each name at least one run" >&2; exit 2; }
[ "$discard" -lt "$periods" ] || { echo "bench/lammps_profiles.sh: DISCARD $discard must be below PERIODS $periods" >&2; exit 2; }
deck=../shared/anchors/lammps
[ -f "$deck/run_driven.in" ] || { echo "bench/lammps_profiles.sh: no LAMMPS deck at $deck" >&2; exit 2; }
command -v lmp > /dev/null && command -v mpirun > /dev/null ||
  { echo "bench/lammps_profiles.sh: lmp or mpirun missing: bash scripts/install-deps.sh --bench" >&2; exit 2; }
cmake --preset release > /dev/null && cmake --build --preset release --target granwave > /dev/null
gw=$PWD/build/release/granwave
rev=$(git describe --always --dirty)  # the revision built, for the record (not the one at its end)
py=/usr/bin/python3
dest=$PWD/bench/results/lammps-profiles-$(date +%Y%m%d-%H%M)  # absolute: the trap may run in the deck's folder
k=2
while [ -e "$dest" ] || [ -e "$dest.part" ]; do
  dest=$PWD/bench/results/lammps-profiles-$(date +%Y%m%d-%H%M)-$k
  k=$((k + 1))
done
work=$(mktemp -d)
trap 'rm -rf "$work" "$dest.part"' EXIT  # a failed or interrupted comparison leaves nothing behind
source bench/waited.sh
mkdir -p "$dest.part" "$work/deck/data"
cp "$deck/run_driven.in" "$deck/params.in" "$work/deck/"
cp "$deck/data/packed_N$n.data" "$work/deck/data/"
# The deck's dump line, with only the columns needed and every digit.
sed -i 's|^if "${DUMP} > 0" then "dump d1 all custom ${DUMP} dump_${tag}_N${N}.lammpstrj id type radius x y vx vy omegaz fx fy"$|if "${DUMP} > 0" then "dump d1 all custom ${DUMP} dump_${tag}_N${N}.lammpstrj id type radius x y" "dump_modify d1 format float %.17g"|' \
  "$work/deck/run_driven.in"
grep -q 'format float %.17g' "$work/deck/run_driven.in" ||
  { echo "bench/lammps_profiles.sh: the deck's dump line has changed; cannot make its dump exact" >&2; exit 1; }
# The deck's dt (params.in: t_col / 50 of its disk pair, kn 4000, e_n 0.9, m_eff 0.5; checked
# against the log below) and its period 1 / f in steps (not a whole number).
dt=$($py -c "import math; print(repr(math.sqrt(math.pi**2 + math.log(0.9)**2) / math.sqrt(4000 / 0.5) / 50))")
period_steps=$($py -c "print(repr(1 / ($f * $dt)))")
nsteps=$($py -c "import math; print(math.ceil($periods * $period_steps) + 1)")
echo "LAMMPS: $periods periods ($nsteps steps of $dt tau, $period_steps per period), dump every $every steps"
# The granwave runs first: the coarse-graining of each LAMMPS dump takes their grid.
# granwave: the deck's case with these periods and this frequency (in Hz at the case's 6 mm:
# f sqrt(g / d)), with each skin of GW_SKINS (0.5 is its default).
hz=$($py -c "import math; print(repr($f * math.sqrt(9.81 / 0.006)))")
# profile_of FIELDS NAME: its E profile into the record as profile_E_NAME.csv, with its two-wave
# c and D as fit_E_NAME.json where it has them (a profile that fits no decaying wave: {}).
profile_of() {
  waited "$gw" analyse "$1" --out "$work/analysis_$2" > /dev/null
  cp "$work/analysis_$2/profile_E.csv" "$dest.part/profile_E_$2.csv"
  "$gw" fit "$dest.part/profile_E_$2.csv" --json > "$dest.part/fit_E_$2.json" 2> /dev/null || echo '{}' > "$dest.part/fit_E_$2.json"
}
for skin in $gw_skins; do
  sed -e "s/^\[drive\]\$/[drive]\nperiods = $periods\ndiscard_periods = $discard/" -e "s/^\[dem\]\$/[dem]\nskin_d = $skin/" \
    -e "s/^frequency_hz = .*/frequency_hz = $hz/" bench/lammps_N$n.toml > "$work/case_$skin.toml"
  grep -q "^frequency_hz = $hz" "$work/case_$skin.toml" || { echo "bench/lammps_profiles.sh: bench/lammps_N$n.toml has no frequency_hz line" >&2; exit 1; }
  echo "granwave: skin $skin d"
  waited "$gw" dem "$work/case_$skin.toml" --out "$work/gw_$skin" --packing "$deck/data/packed_N$n.data" --threads 2 \
    --json > "$dest.part/granwave_skin$skin.json" 2> /dev/null
  profile_of "$work/gw_$skin/fields.nc" "granwave_skin$skin"
done
# LAMMPS on each number of ranks and with each neighbour skin: realisations of its run (the
# ranks' decomposition and the list's rebuild steps change the order of its force sums), each
# dump coarse-grained and removed.
read -r gw_first _ <<< "$gw_skins"
read -r omega nx nz < <($py -c "import netCDF4; d = netCDF4.Dataset('$work/gw_$gw_first/fields.nc')
print(repr(float(d.getncattr('omega'))), len(d.dimensions['x']), len(d.dimensions['z']))")
here=$PWD
names=()
for skin in $gw_skins; do names+=("granwave_skin$skin"); done
for ranks in $ranks_list; do
  for lskin in $lammps_skins; do
    name=lammps_${ranks}rank
    [ "$lskin" = 0.2 ] || name=${name}_skin$lskin
    names+=("$name")
    echo "LAMMPS on $ranks rank(s), neighbour skin $lskin d"
    sed "s/^neighbor 0.2 bin\$/neighbor $lskin bin/" "$deck/params.in" > "$work/deck/params.in"
    grep -q "^neighbor $lskin bin\$" "$work/deck/params.in" ||
      { echo "bench/lammps_profiles.sh: the deck's params.in has no 'neighbor 0.2 bin' line; cannot set its skin" >&2; exit 1; }
    cd "$work/deck"  # (not a subshell: the script's trap would wait for it, and not stop LAMMPS)
    waited mpirun --allow-run-as-root --oversubscribe -np "$ranks" lmp -in run_driven.in -var N "$n" -var L "$width" -var f "$f" \
      -var nsteps "$nsteps" -var DUMP "$every" -var tag cmp -log log.lammps -screen none > /dev/null
    cd "$here"
    cp "$work/deck/log.lammps" "$dest.part/$name.log"
    logged=$(sed -n 's/^RUN: .* f=\([^ ]*\) .* dt=\([^ ]*\) .*/\1 \2/p' "$work/deck/log.lammps")
    $py -c "import sys; f, dt = map(float, sys.argv[1].split()); sys.exit(0 if abs(f / $f - 1) < 1e-12 and abs(dt / $dt - 1) < 1e-12 else 1)" "$logged" ||
      { echo "bench/lammps_profiles.sh: the deck ran f, dt = $logged, not $f and $dt" >&2; exit 1; }
    echo "coarse-graining the LAMMPS dump on granwave's $nx x $nz cells"
    waited "$gw" coarse-grain "$work/deck/dump_cmp_N$n.lammpstrj" --out "$work/$name.cg" \
      --period-steps "$period_steps" --omega "$omega" --discard-periods "$discard" --nx "$nx" --nz "$nz"
    rm -f "$work/deck/dump_cmp_N$n.lammpstrj"
    profile_of "$work/$name.cg/fields.nc" "$name"
  done
done
$py - "$dest.part" "$periods" "$discard" "$every" "$rev" "$n" "$width" "$f" "${names[@]}" \
  > "$dest.part/table.md" <<'PY'
import json
import sys
import numpy as np
sys.path.insert(0, "examples")
from own_fields import read_profile
d, periods, discard, every, rev, n, width, f = sys.argv[1:9]
names = sys.argv[9:]
p = {k: read_profile(f"{d}/profile_E_{k}.csv")[1] for k in names}
width_d = float(width)
print(f"# LAMMPS and granwave: the E profile of the shared {int(n):,}-disk packing driven at f = {f} / tau, "
      f"{periods} periods, {discard} discarded (bench/lammps_profiles.sh, revision {rev}; LAMMPS dumped every "
      f"{every} steps)\n")
print("| run | two-wave c | two-wave D |")
print("|---|---|---|")
for k in names:
    j = json.load(open(f"{d}/fit_E_{k}.json"))
    if "c" in j:
        print(f"| {k} | {j['c']:.5f} ± {j['c_err']:.5f} | {j['D']:.5f} ± {j['D_err']:.5f} |")
    else:
        print(f"| {k} | (no decaying wave fits) | |")
print()
print("| pair | chi^2 / dof, all z | chi^2 / dof, 5 d from the walls | dof | mean \\|P\\| of the first 8 rows |")
print("|---|---|---|---|---|")
for a, b in [(names[i], names[j]) for i in range(len(names)) for j in range(i + 1, len(names))]:
    g, l = p[a], p[b]
    assert np.abs(g[:, 0] - l[:, 0]).max() < 1e-9, "the profiles' z differ"
    chi = (g[:, 1] - l[:, 1]) ** 2 / (g[:, 3] ** 2 + l[:, 3] ** 2) + (g[:, 2] - l[:, 2]) ** 2 / (g[:, 4] ** 2 + l[:, 4] ** 2)
    m = (g[:, 0] > 5 / width_d) & (g[:, 0] < g[-1, 0] - 5 / width_d)
    amp = lambda q: np.hypot(q[:8, 1], q[:8, 2]).mean()
    print(f"| {a} / {b} | {chi.sum() / (2 * len(g)):.2f} | {chi[m].sum() / (2 * m.sum()):.2f} | {2 * len(g)} | "
          f"{amp(g):.3f} / {amp(l):.3f} |")
PY
mv "$dest.part" "$dest"
cat "$dest/table.md"
echo "recorded in $dest"
