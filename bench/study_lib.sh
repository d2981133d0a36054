# Sourced by the bench studies (relax_study.sh, prep_study.sh): the binary, the study's folder
# and its case files. The caller sets `script` (its name, for messages) and has already cd'd to
# the checkout, with the caller's paths made absolute.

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

# set_key FILE SECTION KEY VALUE: FILE, a resolved case (which writes every key, once per
# section), with KEY in [SECTION] set to VALUE, on stdout; exit status 1 if it has no such key.
set_key() {
  awk -v sec="[$2]" -v key="$3" -v val="$4" -v by="${script##*/}" '
    /^\[/ { in_sec = ($1 == sec) }
    in_sec && $1 == key { print key " = " val "  # (" by ")"; found = 1; next }
    { print }
    END { if (!found) exit 1 }' "$1"
}
