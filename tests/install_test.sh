#!/usr/bin/env bash
# cmake --install into a scratch prefix, then moved elsewhere (about a minute: the quick case's
# packing): the binary, report script, cases, examples, docs, man page and bash completion in
# place; the moved copy, run from outside the checkout, runs share/granwave/cases/quick.toml
# with its report through its own report.py (never the source tree's); and the completion
# offers the subcommands, a subcommand's options and an option's words.
set -u
build=$1
src=$2
source "$src/tests/check_lib.sh"
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log" 2>&1
check "cmake --install exits 0" test $? -eq 0
mv "$tmp/prefix" "$tmp/moved"
p=$tmp/moved
for f in bin/granwave share/granwave/report.py share/granwave/cases/quick.toml share/granwave/cases/letter/fig3.toml \
  share/granwave/cases/studies/letter-map.toml share/granwave/examples/own_fields.py share/doc/granwave/physics.md \
  share/doc/granwave/README.md share/bash-completion/completions/granwave; do
  check "installed: $f" test -s "$p/$f"
done
if command -v help2man > /dev/null; then
  check "installed: the man page" test -s "$p/share/man/man1/granwave.1"
  check "... naming every subcommand" bash -c "for s in run dem prepare coarse-grain report fit; do
    grep -q \"granwave \$s\" '$p/share/man/man1/granwave.1' || exit 1; done"
  if command -v man > /dev/null; then
    check "... which man renders without warnings" bash -c "man -l '$p/share/man/man1/granwave.1' 2>&1 > /dev/null | grep -q . && exit 1 || exit 0"
  fi
fi
# The installed report.py is the one run: it leaves a mark the source tree's does not.
sed -i 's|^import sys$|import sys; open(sys.argv[1] + "/installed-report-script-ran", "w").close()|' "$p/share/granwave/report.py"
mkdir -p "$tmp/elsewhere"
(cd "$tmp/elsewhere" && env -u GRANWAVE_REPORT_SCRIPT GRANWAVE_CACHE="$tmp/cache" "$p/bin/granwave" run \
  "$p/share/granwave/cases/quick.toml" --out quick --threads 2 > "$tmp/run.out" 2> "$tmp/run.err")
check "the moved installation runs the quick case, exit 0" test $? -eq 0
check "... with its report" test -s "$tmp/elsewhere/quick/report.html"
check "... made by the installed report.py" test -e "$tmp/elsewhere/quick/installed-report-script-ran"
rm "$p/share/granwave/report.py"
(cd "$tmp/elsewhere" && env -u GRANWAVE_REPORT_SCRIPT "$p/bin/granwave" report quick > /dev/null 2> "$tmp/rep.err")
check "without its report.py, granwave report fails" test $? -ne 0
check "... naming where it looked, not the source tree's copy" grep -qF "$p/share/granwave/report.py" "$tmp/rep.err"
(cd "$tmp/elsewhere" && GRANWAVE_REPORT_SCRIPT="$src/scripts/report.py" "$p/bin/granwave" report quick > /dev/null 2>&1)
check "GRANWAVE_REPORT_SCRIPT still overrides" test $? -eq 0
# The completion, as bash calls it.
complete_words() {  # complete_words WORD...: COMPREPLY for the last word
  bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$((${#COMP_WORDS[@]} - 1)); _granwave; echo "${COMPREPLY[*]}"' \
    _ "$p/share/bash-completion/completions/granwave" "$@"
}
check "completion: the subcommands" test "$(complete_words "$p/bin/granwave" r)" = "run report"
check "completion: a subcommand's options" bash -c "grep -qw -- --packing-cache <<< '$(complete_words "$p/bin/granwave" run --pa)'"
check "completion: every option of run --help" bash -c "for o in \$('$p/bin/granwave' run --help | grep -o -- '--[a-z][a-z-]*' | sort -u); do
  grep -qw -- \"\$o\" <<< '$(complete_words "$p/bin/granwave" run --)' || { echo missing \$o; exit 1; }; done"
check "completion: --engine's words" test "$(complete_words "$p/bin/granwave" dem --engine "")" = "granwave lammps"
check "completion: help SUBCOMMAND" test "$(complete_words "$p/bin/granwave" help co)" = "continuum coarse-grain"
finish
