#!/usr/bin/env bash
# The command line as a user meets it: exit codes, messages, files and JSON.
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
py=/usr/bin/python3

"$gw" --version > "$tmp/v" 2>&1
check "--version prints version and revision" grep -q "granwave .* (rev " "$tmp/v"
"$gw" --help > "$tmp/h" 2>&1
check "--help lists working subcommands" grep -q "continuum" "$tmp/h"
"$gw" continuum --help > /dev/null 2>&1
check "subcommand --help exits 0" test $? -eq 0

"$gw" dispersion --c 0.025 --D 0.01 --omega 1 --k 6.283185307179586 --json > "$tmp/d.json" 2> "$tmp/d.err"
check "dispersion --json exits 0" test $? -eq 0
check "dispersion --json is JSON with q.re, q.im" "$py" -c "
import json,sys; j=json.load(open('$tmp/d.json'))
sys.exit(0 if abs(j['q']['re']+39.5237)<1e-3 and abs(j['q']['im']-1.26506)<1e-4 else 1)"
check "dispersion --json writes nothing to stderr" test ! -s "$tmp/d.err"
"$gw" dispersion --c 0 --D 0.01 --omega 1 --k 1 > /dev/null 2> "$tmp/e"
check "dispersion c = 0 exits 2" test $? -eq 2
check "dispersion message names the option" grep -q -- "--c = 0: must be a finite number > 0" "$tmp/e"
"$gw" dispersion --c 0.1 --D inf --omega 1 --k 1 > /dev/null 2>&1
check "dispersion D = inf exits 2" test $? -eq 2
"$gw" dispersion --c 0.1 > /dev/null 2>&1
check "missing argument exits 2" test $? -eq 2
"$gw" frobnicate > /dev/null 2>&1
check "unknown subcommand exits 2" test $? -eq 2

printf '[drive]\nbogus = 1\n' > "$tmp/bad.toml"
"$gw" continuum "$tmp/bad.toml" --out "$tmp/bad" > /dev/null 2> "$tmp/e"
check "unknown key exits 2" test $? -eq 2
check "message names file, key and value" grep -q "bad.toml: drive.bogus = 1: unknown key" "$tmp/e"
check "bad input leaves no output directory" test ! -e "$tmp/bad"
"$gw" continuum /nonexistent.toml --out "$tmp/x" > /dev/null 2>&1
check "missing case file exits 2" test $? -eq 2

cat > "$tmp/small.toml" <<TOML
[continuum]
c = 0.04
D = 0.004
height = 0.3
nx = 16
nz = 80
periods = 12
discard_periods = 10
TOML
for m in time frequency; do
  "$gw" continuum "$tmp/small.toml" --out "$tmp/$m" --method $m --json > "$tmp/$m.json" 2> "$tmp/$m.err"
  check "continuum --method $m exits 0" test $? -eq 0
  for f in fields.nc profile_E.csv continuum.json case.resolved.toml; do
    check "continuum $m writes $f" test -s "$tmp/$m/$f"
  done
  check "no temporary file left ($m)" test -z "$(ls -A "$tmp/$m" | grep '^\.tmp' || true)"
  for key in omega k field source c D height top_boundary; do
    check "profile header has $key ($m)" grep -q "^# $key = " "$tmp/$m/profile_E.csv"
  done
  check "profile column row ($m)" grep -q "^z,re,im,re_err,im_err$" "$tmp/$m/profile_E.csv"
  check "resolved case reads back ($m)" "$gw" case "$tmp/$m/case.resolved.toml" > /dev/null
  check "continuum --json is JSON ($m)" "$py" -c "import json; json.load(open('$tmp/$m.json'))"
  check "fields.nc is NetCDF with (time, z, x) ($m)" sh -c "ncdump -h '$tmp/$m/fields.nc' | grep -q 'double E(time, z, x)'"
  check "fields.nc carries CF units ($m)" sh -c "ncdump -h '$tmp/$m/fields.nc' | grep -q 'Conventions = \"CF-1.8\"'"
done
"$gw" continuum "$tmp/small.toml" --out "$tmp/fd2" --method frequency -- -ksp_type gmres -pc_type lu -ksp_view > "$tmp/kv" 2>&1
check "PETSc options after -- reach PETSc" grep -q "type: gmres" "$tmp/kv"
"$gw" continuum "$tmp/small.toml" --out "$tmp/m" --method sideways > /dev/null 2>&1
check "bad --method exits 2" test $? -eq 2

"$gw" analyse "$tmp/time/fields.nc" --out "$tmp/an" > /dev/null 2>&1
check "analyse exits 0" test $? -eq 0
for f in profile_E.csv spectrum.nc analysis.json; do check "analyse writes $f" test -s "$tmp/an/$f"; done
"$gw" analyse "$tmp/time/fields.nc" --out "$tmp/an11" --discard-periods 11 > /dev/null 2>&1
check "analyse --discard-periods overrides the file's" grep -q "^# discard_periods = 11$" "$tmp/an11/profile_E.csv"
check "analyse --discard-periods leaves the rest" grep -q "^# periods = 1$" "$tmp/an11/profile_E.csv"
check_rejects "analyse --discard-periods beyond the run" "with 12 discarded by --discard-periods" \
  "$gw" analyse "$tmp/time/fields.nc" --out "$tmp/an12" --discard-periods 12
check "nothing written for it" test ! -e "$tmp/an12"
check_rejects "analyse --discard-periods -1" "--discard-periods: must be a whole number >= 0" \
  "$gw" analyse "$tmp/time/fields.nc" --out "$tmp/an12" --discard-periods -1
"$gw" fit "$tmp/an/profile_E.csv" --json --out "$tmp/fit" > "$tmp/fit.json" 2> /dev/null
check "fit exits 0" test $? -eq 0
check "fit JSON has q, c, D, errors, status" "$py" -c "
import json,sys; j=json.load(open('$tmp/fit.json'))
need=['q','c','D','c_err','D_err','status','message']
sys.exit(0 if all(k in j for k in need) and j['status']=='converged' and abs(j['c']/0.04-1)<5e-3 else 1)"
check "fit --out writes fit.json" test -s "$tmp/fit/fit.json"
"$gw" fit "$tmp/an/profile_E.csv" "$tmp/time/profile_E.csv" --json > "$tmp/joint.json" 2> /dev/null
check "joint fit exits 0" test $? -eq 0
check "joint fit lists its profiles" "$py" -c "import json,sys; sys.exit(0 if len(json.load(open('$tmp/joint.json'))['profiles'])==2 else 1)"
printf 'z,re,im,re_err,im_err\n0,1,0,,\n' > "$tmp/nohdr.csv"
"$gw" fit "$tmp/nohdr.csv" > /dev/null 2> "$tmp/e"
check "fit of a profile without omega exits 2" test $? -eq 2
check "fit message names the file and key" grep -q "nohdr.csv: omega" "$tmp/e"
"$gw" fit /nonexistent.csv > /dev/null 2>&1
check "fit of a missing file exits 2" test $? -eq 2
"$gw" analyse /nonexistent.nc --out "$tmp/x" > /dev/null 2>&1
check "analyse of a missing file exits 2" test $? -eq 2

# granwave dem and prepare write OUT/granwave.log as granwave run does: the command, the
# version, the machine, each summary line and how it ended; a resumed run's goes on after the
# interrupted one's; an error's message is its last line.
"$gw" prepare "$src/tests/data/tiny_run.toml" --out "$tmp/logp" --threads 2 > /dev/null 2>&1
check "prepare's granwave.log: the command, the packing, the end" bash -c "grep -q '^command: .* prepare ' '$tmp/logp/granwave.log' &&
  grep -q 'packing.gwp: 700 disks' '$tmp/logp/granwave.log' && tail -1 '$tmp/logp/granwave.log' | grep -q 'finished: ok'"
"$gw" dem "$src/tests/data/tiny_run.toml" --out "$tmp/logd" --packing "$tmp/logp/packing.gwp" --steps 512 > /dev/null 2>&1
check "dem's granwave.log: the engine's settings, the run, the end" bash -c "grep -q 'dt = .* steps/period' '$tmp/logd/granwave.log' &&
  grep -q '700 disks x 512 steps' '$tmp/logd/granwave.log' && tail -1 '$tmp/logd/granwave.log' | grep -q 'finished: ok'"
"$gw" dem "$src/tests/data/tiny_run.toml" --out "$tmp/logd" --resume > /dev/null 2>&1
check "... a failed resume appends its reason to it" bash -c "[ \$(grep -c '^command:' '$tmp/logd/granwave.log') -eq 2 ] &&
  tail -1 '$tmp/logd/granwave.log' | grep -q 'stopped: .*no checkpoint to resume from'"
"$gw" prepare "$src/cases/quick.toml" --out "$tmp/prep-none" --resume > /dev/null 2> "$tmp/e"
check "prepare --resume without a checkpoint exits 2" test $? -eq 2
check "its message names the checkpoint" grep -q "prep-none/prepare.checkpoint: no checkpoint to resume from" "$tmp/e"
check "and it writes nothing" test ! -e "$tmp/prep-none"

# The report script is started with an argument vector, no shell: a folder whose name would
# close a quote and run a command is one argument, and a failing script is a failure.
hostile="$tmp/x'; touch $tmp/INJECTED; echo ' é"
mkdir -p "$hostile"
echo '{}' > "$hostile/run.json"
cat > "$tmp/argv_report.py" <<'PY'
import sys
open(sys.argv[1] + "/argv.txt", "w").write(sys.argv[1])
PY
GRANWAVE_REPORT_SCRIPT="$tmp/argv_report.py" "$gw" report "$hostile" > /dev/null 2>&1
check "report into a hostile folder name exits 0" test $? -eq 0
check "no shell ran the name's command" test ! -e "$tmp/INJECTED"
check "the script got the path as one argument" bash -c "[ \"\$(cat \"\$1/argv.txt\")\" = \"\$1\" ]" _ "$hostile"
printf 'import sys\nsys.exit(1)\n' > "$tmp/failing_report.py"
GRANWAVE_REPORT_SCRIPT="$tmp/failing_report.py" "$gw" report "$hostile" > /dev/null 2> "$tmp/e"
check "a failing report script makes report exit 1" test $? -eq 1
check "and granwave does not say it wrote the report" bash -c "! grep -q 'wrote' '$tmp/e'"

# A directory whose name ends in .toml is no case file: not as an argument, not in a study folder.
mkdir -p "$tmp/dir.toml" "$tmp/studydir/b.toml"
check_rejects "a directory given as a case" "is a directory, not a case file" "$gw" prepare "$tmp/dir.toml" --out "$tmp/dirprep"
check "and it writes nothing" test ! -e "$tmp/dirprep"
check_rejects "a study folder holding only a directory b.toml" "holds no case files" "$gw" run "$tmp/studydir" --out "$tmp/dirstudy"
check "nor does the study" test ! -e "$tmp/dirstudy"

# SIGINT during the frequency-domain continuum (one LU factorisation of ~7 s, not
# interruptible): it stops once the solve returns, exit 1, with no fields.nc.
printf '[continuum]\nmethod = "frequency"\nnx = 256\nnz = 960\n' > "$tmp/fd.toml"
"$gw" continuum "$tmp/fd.toml" --out "$tmp/fd" > /dev/null 2> "$tmp/fd.err" &
pid=$!
sleep 2
kill -INT $pid
wait $pid
check "SIGINT stops the frequency-domain continuum with exit 1" test $? -eq 1
check "saying so" grep -q "interrupted" "$tmp/fd.err"
check "with no fields.nc written" test ! -e "$tmp/fd/fields.nc"

# A case too large for the machine's memory is refused before anything is written.
printf '[sampling]\nnx = 4096\nnz = 4096\n' > "$tmp/huge.toml"
check_rejects "a case needing more memory than there is" "sampling.nx, sampling.nz = an estimated" \
  "$gw" run "$tmp/huge.toml" --out "$tmp/huge" --no-report
check "and it writes nothing" test ! -e "$tmp/huge"
GRANWAVE_MEMORY_LIMIT=1M "$gw" prepare "$tmp/huge.toml" --out "$tmp/huge" > /dev/null 2> "$tmp/mem.err"
check "GRANWAVE_MEMORY_LIMIT sets the limit (exit 2)" test $? -eq 2
check "named in the message" grep -q "GRANWAVE_MEMORY_LIMIT" "$tmp/mem.err"

# A study file: --dry-run checks it and every case it makes, prints each run with its packing
# and cost, and writes nothing; a bad value names the point and the axis.
cp "$src/tests/data/tiny_run.toml" "$tmp/base.toml"
printf '[study]\nbase = "base.toml"\nseeds = 2\n[sweep]\n"drive.frequency_hz" = [20, 30]\n' > "$tmp/st.toml"
"$gw" run "$tmp/st.toml" --out "$tmp/st" --dry-run > /dev/null 2> "$tmp/st.err"
check "a study's dry run exits 0" test $? -eq 0
check "listing its four runs and two packings" grep -q "^4 runs, 2 distinct packings" "$tmp/st.err"
check "naming each run's point and seed" grep -q "p01_s.*drive.frequency_hz = 30" "$tmp/st.err"
check "and writing nothing" test ! -e "$tmp/st"
"$gw" run "$tmp/st.toml" --out "$tmp/st" --dry-run --engine lammps > /dev/null 2> "$tmp/stl.err"
check "a LAMMPS study's dry run prices it at LAMMPS' one-rank rate, not the own engine's" bash -c \
  "grep -q 'h for the LAMMPS engine' '$tmp/stl.err' && ! grep -q 'for granwave.s engine' '$tmp/stl.err'"
printf '[study]\nbase = "base.toml"\n[sweep]\n"drive.frequency_hz" = [20, -30]\n' > "$tmp/badst.toml"
check_rejects "a study value its key refuses" "p01, drive.frequency_hz = -30" "$gw" run "$tmp/badst.toml" --out "$tmp/badst" --dry-run
check "and it writes nothing" test ! -e "$tmp/badst"

finish
