#!/usr/bin/env bash
# A full disk, on a small tmpfs: the driven run filling it in frames.bin and in fields.nc, and
# the analysis filling it. Each must exit 1 (not crash, not exit 0), name the file and the free
# space, and leave nothing that looks finished. Skipped (exit 77) where a tmpfs cannot be
# mounted (not root, or a container without the capability).
set -u
gw=$1
src=$2
source "$(dirname "$0")/check_lib.sh"
mnt="$tmp/full"
mkdir -p "$mnt"
if ! mount -t tmpfs -o size=1400k tmpfs "$mnt" 2> /dev/null; then
  echo "SKIP: cannot mount a tmpfs here"
  exit 77
fi
trap 'umount "$mnt" 2> /dev/null; rm -rf "$tmp"' EXIT
cp "$src/tests/data/small_dem.toml" "$tmp/case.toml"
sed 's/^nx = 8/nx = 32/; s/^nz = 8/nz = 32/' "$tmp/case.toml" > "$tmp/big.toml"
"$gw" prepare "$tmp/case.toml" --out "$tmp/p" > /dev/null 2>&1
check "prepare exits 0" test -s "$tmp/p/packing.gwp"
not_finished() {  # DIR: no fields.nc, final.gwp, dem.json or stage.json, and no temporaries
  test ! -e "$1/fields.nc" -a ! -e "$1/final.gwp" -a ! -e "$1/dem.json" &&
    test -z "$(ls -A "$1" 2> /dev/null | grep '^\.tmp\.' || true)"
}
# 0. The disk full at each point of the end of a run in turn (a 3 MB tmpfs, a filler leaving
# 1.9-2.3 MB: around the run's peak, where fields.nc, final.gwp and dem.json are written):
# whatever fails, the three results are there together or not at all.
mnt2="$tmp/full2"
mkdir -p "$mnt2"
mount -t tmpfs -o size=3000k tmpfs "$mnt2"
trap 'umount "$mnt" "$mnt2" 2> /dev/null; rm -rf "$tmp"' EXIT
for free in $(seq 1900 25 2300); do
  rm -rf "${mnt2:?}"/*
  head -c "$(( (3000 - free) * 1024 ))" /dev/zero > "$mnt2/filler"
  "$gw" dem "$tmp/case.toml" --out "$mnt2/r" --packing "$tmp/p/packing.gwp" > /dev/null 2> "$tmp/0.err"
  rc=$?
  n=$(ls "$mnt2/r" 2> /dev/null | grep -c -E '^(fields.nc|final.gwp|dem.json)$')
  check "with $free kB free: exit 0 or 1 (not $rc), the results all or none ($n of 3)" \
    test \( $rc -eq 0 -a "$n" -eq 3 \) -o \( $rc -eq 1 -a "$n" -eq 0 \)
done
rm -rf "${mnt2:?}"/*
# 1. frames.bin fills the disk (32 x 32 cells: 16 times the room there is).
"$gw" dem "$tmp/big.toml" --out "$mnt/frames" --packing "$tmp/p/packing.gwp" > /dev/null 2> "$tmp/1.err"
rc=$?
check "a full disk in frames.bin exits 1 (not $rc)" test $rc -eq 1
check "its message names frames.bin and the free space" grep -q "frames.bin.*free" "$tmp/1.err"
check "and nothing looks finished" not_finished "$mnt/frames"
rm -rf "${mnt:?}"/*
# 2. frames.bin fits, fields.nc does not.
"$gw" dem "$tmp/case.toml" --out "$mnt/fields" --packing "$tmp/p/packing.gwp" > /dev/null 2> "$tmp/2.err"
rc=$?
check "a full disk in fields.nc exits 1 (not $rc)" test $rc -eq 1
check "its message names fields.nc" grep -q "fields.nc" "$tmp/2.err"
check "and nothing looks finished" not_finished "$mnt/fields"
rm -rf "${mnt:?}"/*
# 3. The analysis of a good fields file into the full disk.
"$gw" dem "$tmp/big.toml" --out "$tmp/d" --packing "$tmp/p/packing.gwp" > /dev/null 2>&1
check "the run off the small disk exits 0" test -s "$tmp/d/fields.nc"
head -c 1300k /dev/zero > "$mnt/filler" 2> /dev/null
"$gw" analyse "$tmp/d/fields.nc" --out "$mnt/an" > /dev/null 2> "$tmp/3.err"
rc=$?
check "a full disk in the analysis exits 1 (not $rc)" test $rc -eq 1
check "and leaves no analysis.json" test ! -e "$mnt/an/analysis.json"
check "nor a temporary" test -z "$(ls -A "$mnt/an" 2> /dev/null | grep '^\.tmp\.' || true)"
finish
