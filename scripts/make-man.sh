#!/usr/bin/env bash
# granwave.1 from the binary's own help text: help2man for the top level, then one section per
# subcommand with its `granwave SUBCOMMAND --help`, so that the page cannot drift from the code.
#   scripts/make-man.sh BUILD/granwave OUT.1
set -euo pipefail
gw=$1
out=$2
inc=$(mktemp)
trap 'rm -f "$inc"' EXIT
# roff: a backslash is \e; a line starting with . or ' would be a request.
esc() { sed -e 's/\\/\\e/g' -e "s/^\([.']\)/\\\\\&\1/"; }
{
  echo "[SUBCOMMANDS]"
  echo "Each subcommand's options, as \`granwave help SUBCOMMAND\` prints them."
  for sub in $("$gw" --help | sed -n '/^Subcommands:/,$p' | awk 'NR > 1 && NF {print $1}'); do
    echo ".SS \"granwave $sub\""
    echo ".nf"
    "$gw" "$sub" --help | esc
    echo ".fi"
  done
  cat <<'ROFF'
[EXIT STATUS]
.TP
.B 0
success
.TP
.B 1
a run or stage failed, or was stopped (SIGINT, SIGTERM): a checkpoint was written; continue with \-\-resume
.TP
.B 2
bad input: the message names the file, the key, the value and the rule; nothing was written
[ENVIRONMENT]
.TP
.B GRANWAVE_CACHE
the packing cache (default $XDG_CACHE_HOME/granwave/packings, else ~/.cache/granwave/packings)
.TP
.B GRANWAVE_REPORT_SCRIPT
another report.py for granwave run and granwave report
.TP
.B GRANWAVE_MEMORY_LIMIT
the memory a case may need, in bytes with K, M, G or T (default: the memory available; 0 for no limit)
[FILES]
.TP
.I share/granwave/cases
the case and study files of the letter's figures, the quick case and the validation cases
.TP
.I share/doc/granwave
the documentation: physics.md, case-files.md, cli.md, run.md, studies.md, lammps.md and the rest
[SEE ALSO]
.BR lmp (1),
.BR mpiexec (1)
ROFF
} > "$inc"
help2man --no-info --section 1 --name "signal propagation through dense granular systems" \
  --include "$inc" --output "$out" "$gw"
