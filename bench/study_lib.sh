# Sourced by the bench studies (relax_study.sh, prep_study.sh): the caller's paths, their
# inputs' checks, the binary, the study's folder, its start and finish, and its case files.
# The caller sets `script` (its name, for messages) and calls study_paths first.

# study_paths [CASE]: the caller's paths are the caller's, so they are made absolute (the case
# into case_arg, empty if none was given; GRANWAVE and RESULTS_DIR in place) before the study
# moves to the checkout, whose cases/ and bench/results the defaults name.
study_paths() {
  case_arg=${1:+$(realpath -ms -- "$1")}
  if [ -n "${GRANWAVE:-}" ]; then GRANWAVE=$(realpath -ms -- "$GRANWAVE"); fi
  if [ -n "${RESULTS_DIR:-}" ]; then RESULTS_DIR=$(realpath -ms -- "$RESULTS_DIR"); fi
  cd "$(dirname "${BASH_SOURCE[0]}")/.."
}

# study_positive V: whether V is a positive number (decimal or exponent notation).
study_positive() {
  [[ $1 =~ ^[0-9]*\.?[0-9]+([eE][-+]?[0-9]+)?$ ]] && awk -v v="$1" 'BEGIN { exit !(v + 0 > 0) }'
}

# study_binary: bin = $GRANWAVE if set (exit 2 if it is not an executable), else
# build/release/granwave, built first.
study_binary() {
  if [ -n "${GRANWAVE:-}" ]; then
    bin=$GRANWAVE
    [ -x "$bin" ] || { echo "$script: GRANWAVE=$bin: not an executable" >&2; exit 2; }
  else
    cmake --preset release > /dev/null && cmake --build --preset release --target granwave > /dev/null
    bin=build/release/granwave
  fi
}

# study_dest CASE KIND: dest = RESULTS_DIR (or bench/results)/<folder>-<case>-KIND-<stamp>, a
# name no earlier study holds (nor its .part); exit 2 if RESULTS_DIR is not a directory.
study_dest() {
  local results=${RESULTS_DIR:-bench/results} name k=2
  [ -d "$results" ] || { echo "$script: RESULTS_DIR=$results: no such directory" >&2; exit 2; }
  name=$(basename "$(dirname "$(realpath "$1")")")-$(basename "$1" .toml)
  dest=$results/$name-$2-$(date +%Y%m%d-%H%M)
  while [ -e "$dest" ] || [ -e "$dest.part" ]; do  # a second study in the same minute
    dest=$results/$name-$2-$(date +%Y%m%d-%H%M)-$k
    k=$((k + 1))
  done
}

# study_start CASE KIND: the study's folder (study_dest; KIND names it) and binary
# (study_binary); a scratch folder `work` and `$dest.part`, both removed at any exit before
# study_finish (a failed or interrupted study leaves nothing behind); a signal to the study
# stopping the granwave it runs too (waited.sh); `resolved`, CASE with every key written out
# (exit 2 on a bad case); `rev`, the checkout's revision.
study_start() {
  study_dest "$1" "$2"
  study_binary
  work=$(mktemp -d)
  trap 'rm -rf "$work" "$dest.part"' EXIT
  source bench/waited.sh
  resolved=$work/case.toml
  "$bin" case "$1" > "$resolved"
  mkdir -p "$dest.part"
  rev=$(git describe --always --dirty 2> /dev/null || echo "(no git)")
}

# study_prepare V OUT: granwave prepare $dest.part/V.toml into OUT on $threads threads, its
# summary kept as V.prepare.json; on failure its log shown and granwave's status the study's
# (2 for bad input).
study_prepare() {
  waited "$bin" prepare "$dest.part/$1.toml" --out "$2" --threads "$threads" --json \
    > "$dest.part/$1.prepare.json" 2> "$work/prepare.log" ||
    { rc=$?; cat "$work/prepare.log" >&2; exit "$rc"; }
}

# study_drive V PACKING WHOSE: granwave run $dest.part/V.toml from PACKING (WHOSE names it in
# the log's first line) with no report; its output in V.log, its fit.json and run.json kept as
# V.fit.json and V.run.json; on failure the log's tail shown and granwave's status the study's.
study_drive() {
  { echo "# granwave run $dest/$1.toml --packing ($3) --threads $threads --no-report; revision $rev"
    waited "$bin" run "$dest.part/$1.toml" --packing "$2" --out "$work/o" \
      --threads "$threads" --no-report 2>&1; } > "$dest.part/$1.log" ||
    { rc=$?; tail -5 "$dest.part/$1.log" >&2; exit "$rc"; }
  cp "$work/o/fit/fit.json" "$dest.part/$1.fit.json"
  cp "$work/o/run.json" "$dest.part/$1.run.json"
  rm -rf "$work/o"
}

# study_finish: the finished study moved into its folder, and its table shown.
study_finish() {
  mv "$dest.part" "$dest"
  cat "$dest/table.md"
  echo "recorded in $dest"
}

# set_key FILE SECTION KEY VALUE: FILE, a resolved case (which writes every key, once per
# section), with KEY in [SECTION] set to VALUE, on stdout; exit status 1 if it has no such key.
set_key() {
  awk -v sec="[$2]" -v key="$3" -v val="$4" -v by="${script##*/}" '
    /^\[/ { in_sec = ($1 == sec) }
    in_sec && $1 == key { print key " = " val "  # (" by ")"; found = 1; next }
    { print }
    END { if (!found) exit 1 }' "$1"
}
