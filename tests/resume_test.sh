#!/usr/bin/env bash
# kill -9 and SIGINT during a driven DEM run, then --resume: the final state and fields must be
# bitwise identical to an uninterrupted run (with a different thread count, too).
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
cp "$src/tests/data/small_dem.toml" "$tmp/case.toml"
"$gw" prepare "$tmp/case.toml" --out "$tmp/p" > /dev/null 2>&1
check "prepare exits 0" test -s "$tmp/p/packing.gwp"
"$gw" dem "$tmp/case.toml" --out "$tmp/full" --packing "$tmp/p/packing.gwp" > /dev/null 2>&1
check "uninterrupted run exits 0" test -s "$tmp/full/final.gwp"
same() {
  cmp -s "$tmp/full/final.gwp" "$1/final.gwp" &&
    [ "$(ncdump -v E,T,szz "$tmp/full/fields.nc" | tail -n +25 | md5sum)" = "$(ncdump -v E,T,szz "$1/fields.nc" | tail -n +25 | md5sum)" ]
}
# kill -9 once a checkpoint exists
"$gw" dem "$tmp/case.toml" --out "$tmp/k" --packing "$tmp/p/packing.gwp" --threads 2 > /dev/null 2>&1 &
pid=$!
for _ in $(seq 200); do [ -e "$tmp/k/checkpoint.bin" ] && break; sleep 0.05; done
kill -9 $pid 2> /dev/null
wait $pid 2> /dev/null
check "killed run left no fields.nc" test ! -e "$tmp/k/fields.nc"
check "killed run left a checkpoint" test -e "$tmp/k/checkpoint.bin"
"$gw" dem "$tmp/case.toml" --out "$tmp/k" --resume > /dev/null 2>&1
check "resume after kill -9 exits 0" test $? -eq 0
check "resume after kill -9 is bitwise identical" same "$tmp/k"
counts() { /usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); print(j['neighbour_rebuilds'], j['contact_events_per_pair_step'])" "$1/dem.json"; }
check "and its dem.json counts the whole run's rebuilds and contact events" test "$(counts "$tmp/k")" = "$(counts "$tmp/full")"
at_step() { /usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['resumed_at_step'])" "$1/dem.json"; }
check "its dem.json says where it resumed (its wall time is that part's)" test "$(at_step "$tmp/k")" -gt 0
check "an uninterrupted run's says 0" test "$(at_step "$tmp/full")" -eq 0
check "resume cleans up frames and checkpoint" test ! -e "$tmp/k/frames.bin" -a ! -e "$tmp/k/checkpoint.bin"
# SIGINT: the run writes a checkpoint and exits 1
"$gw" dem "$tmp/case.toml" --out "$tmp/i" --packing "$tmp/p/packing.gwp" > /dev/null 2> "$tmp/i.err" &
pid=$!
for _ in $(seq 200); do [ -e "$tmp/i/frames.bin" ] && [ -s "$tmp/i/frames.bin" ] && break; sleep 0.05; done
kill -INT $pid
wait $pid
rc=$?
check "SIGINT exits 1" test $rc -eq 1
check "SIGINT message says how to resume" grep -q -- "--resume" "$tmp/i.err"
"$gw" dem "$tmp/case.toml" --out "$tmp/i" --resume > /dev/null 2>&1
check "resume after SIGINT is bitwise identical" same "$tmp/i"
# a different case cannot resume
sed 's/periods = 16/periods = 17/' "$tmp/case.toml" > "$tmp/other.toml"
"$gw" dem "$tmp/case.toml" --out "$tmp/o" --packing "$tmp/p/packing.gwp" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 200); do [ -e "$tmp/o/checkpoint.bin" ] && break; sleep 0.05; done
kill -9 $pid 2> /dev/null; wait $pid 2> /dev/null
"$gw" dem "$tmp/other.toml" --out "$tmp/o" --resume > /dev/null 2> "$tmp/o.err"
check "resume with another case exits 2" test $? -eq 2
# A damaged checkpoint or frames.bin is refused (exit 2, naming the file and why); the
# undamaged pair still resumes bit for bit.
cp "$tmp/o/checkpoint.bin" "$tmp/ck.bak"
cp "$tmp/o/frames.bin" "$tmp/fr.bak"
flip() { /usr/bin/python3 -c "
import sys; f, at = sys.argv[1], int(sys.argv[2]); b = bytearray(open(f, 'rb').read()); b[at] ^= 0x10; open(f, 'wb').write(b)" "$@"; }
flip "$tmp/o/checkpoint.bin" 2000
"$gw" dem "$tmp/case.toml" --out "$tmp/o" --resume > /dev/null 2> "$tmp/o.err"
check "a checkpoint with one flipped bit is refused with exit 2" test $? -eq 2
check "its message names the file and the CRC" grep -q "checkpoint.bin.*CRC-32" "$tmp/o.err"
cp "$tmp/ck.bak" "$tmp/o/checkpoint.bin"
truncate -s 1000 "$tmp/o/frames.bin"
"$gw" dem "$tmp/case.toml" --out "$tmp/o" --resume > /dev/null 2> "$tmp/o.err"
check "a frames.bin cut short of the checkpoint is refused with exit 2" test $? -eq 2
check "its message names frames.bin and the windows" grep -q "frames.bin.*windows" "$tmp/o.err"
cp "$tmp/fr.bak" "$tmp/o/frames.bin"
flip "$tmp/o/frames.bin" 100
"$gw" dem "$tmp/case.toml" --out "$tmp/o" --resume > /dev/null 2> "$tmp/o.err"
check "a frames.bin with one flipped bit is refused with exit 2" test $? -eq 2
check "its message names frames.bin and the CRC" grep -q "frames.bin.*CRC-32" "$tmp/o.err"
cp "$tmp/fr.bak" "$tmp/o/frames.bin"
"$gw" dem "$tmp/case.toml" --out "$tmp/o" --resume > /dev/null 2>&1
check "the undamaged checkpoint and frames resume bit for bit" same "$tmp/o"
# Two writers of one folder: the second exits 2 at once naming the first's PID; once the first
# has ended (here by SIGINT), the folder is free.
sed 's/periods = 16/periods = 400/' "$tmp/case.toml" > "$tmp/long.toml"
"$gw" dem "$tmp/long.toml" --out "$tmp/l" --packing "$tmp/p/packing.gwp" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 200); do [ -s "$tmp/l/.granwave.lock" ] && break; sleep 0.05; done
"$gw" dem "$tmp/case.toml" --out "$tmp/l" --packing "$tmp/p/packing.gwp" > /dev/null 2> "$tmp/l.err"
check "a second run on a folder in use exits 2" test $? -eq 2
check "naming the first one's pid" grep -q "pid $pid" "$tmp/l.err"
kill -INT $pid
wait $pid
check "the first one stops as asked (exit 1)" test $? -eq 1
"$gw" dem "$tmp/case.toml" --out "$tmp/l" --packing "$tmp/p/packing.gwp" > /dev/null 2>&1
check "and then the folder is free" test $? -eq 0 -a -s "$tmp/l/final.gwp"
finish
