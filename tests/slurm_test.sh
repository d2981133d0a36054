#!/usr/bin/env bash
# A real scheduler (label "slurm"): Debian's slurm-wlm on this machine, munge, slurmctld and
# slurmd started here for the test (as root), runs a tiny study as a job array from the Slurm
# script in docs/studies.md, and `granwave report` gathers it: the serial run's numbers.
# Skipped (exit 77) without slurm-wlm or root.
set -u
gw=$(readlink -f "$1") src=$2
. "$src/tests/check_lib.sh"
for c in slurmctld slurmd munged sbatch; do command -v $c > /dev/null || { echo "skipped: no $c (slurm-wlm)"; exit 77; }; done
[ "$(id -u)" -eq 0 ] || { echo "skipped: the daemons run as root here"; exit 77; }
py=/usr/bin/python3
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool"
stop() {
  [ -f "$tmp/slurmd.pid" ] && kill "$(cat "$tmp/slurmd.pid")" 2> /dev/null
  [ -f "$tmp/slurmctld.pid" ] && kill "$(cat "$tmp/slurmctld.pid")" 2> /dev/null
  [ -f "$tmp/munge/munged.pid" ] && kill "$(cat "$tmp/munge/munged.pid")" 2> /dev/null
  sleep 1
  rm -rf "$tmp"
}
trap stop EXIT
# munge with its own key and socket; Slurm told where they are.
head -c 1024 /dev/urandom > "$tmp/munge/munge.key"
chmod 400 "$tmp/munge/munge.key"
chmod 700 "$tmp/munge"
munged -f --key-file="$tmp/munge/munge.key" --socket="$tmp/munge/sock" --pid-file="$tmp/munge/munged.pid" \
  --log-file="$tmp/munge/munged.log" --seed-file="$tmp/munge/seed" || { echo "FAIL: munged did not start"; exit 1; }
host=$(hostname -s)
port=$((20000 + RANDOM % 20000))
cat > "$tmp/slurm.conf" <<CONF
ClusterName=granwave-test
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
NodeName=$host CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -i || { echo "FAIL: slurmctld did not start"; cat "$tmp/slurmctld.log"; exit 1; }
slurmd || { echo "FAIL: slurmd did not start"; cat "$tmp/slurmd.log"; exit 1; }
for _ in $(seq 30); do sinfo -h -o %T 2> /dev/null | grep -q idle && break; sleep 1; done
check "the test's Slurm has an idle node" bash -c "sinfo -h -o %T | grep -q idle"

# The tiny study, and the docs' array script with its paths made this test's.
cp "$src/tests/data/tiny_run.toml" "$tmp/tiny.toml"
printf '[study]\nbase = "tiny.toml"\nseeds = 2\n[sweep]\n"drive.amplitude_d" = [0.3, 0.6]\n' > "$tmp/amp.toml"
"$py" - "$src/docs/studies.md" "$tmp/array.sh" "$gw" "$tmp" <<'PY'
import re, sys
doc, out, gw, tmp = sys.argv[1:]
text = open(doc).read()
script = re.search(r"A Slurm\s+job array:\s*```bash\n(.*?)```", text, re.S).group(1)
script = (script.replace("granwave run", gw + " run").replace("study.toml", tmp + "/amp.toml")
          .replace("/shared/out/study", tmp + "/out").replace("/shared/cache", tmp + "/cache"))
open(out, "w").write(script)
PY
check "the docs' Slurm array script was found" test -s "$tmp/array.sh"
# Four runs, two array tasks of one core each (the command line overrides the script's #SBATCH).
sbatch --wait --array=0-1 --cpus-per-task=1 -o "$tmp/task_%a.log" -D "$tmp" "$tmp/array.sh" > "$tmp/sbatch.out" 2>&1
check "the array job ends with exit 0" test $? -eq 0
[ -s "$tmp/out/study.json" ] || { cat "$tmp/sbatch.out" "$tmp"/task_*.log | tail -20; }
"$gw" report "$tmp/out" > /dev/null 2> "$tmp/report.err"
check "granwave report gathers it complete (exit 0)" test $? -eq 0
"$gw" run "$tmp/amp.toml" --out "$tmp/serial" --packing-cache "$tmp/cache" --jobs 1 --no-report > /dev/null 2>&1
check "its points and joint fit are a serial run's to the last digit" "$py" -c "
import json,sys
a=json.load(open('$tmp/serial/study.json')); b=json.load(open('$tmp/out/study.json'))
sys.exit(0 if b['complete'] and [p['ensemble'] for p in a['points']]==[p['ensemble'] for p in b['points']] and a['joint']['c']==b['joint']['c'] else 1)"
check "each packing prepared once, by the array's tasks" test "$(cat "$tmp"/task_*.log | grep -c 'preparing a packing')" -eq 2
finish
