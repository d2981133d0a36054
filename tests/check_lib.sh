# Shared by the shell tests: a scratch directory removed on exit, `check NAME COMMAND...`
# counting passes and failures, `check_rejects` for bad input, `check_study_run` and
# `check_study_interrupted` for the bench studies' runs, and `finish` printing the closing line
# ctest's log shows.
# Usage: source tests/check_lib.sh  (after setting gw and src)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0 passes=0
check() {  # check NAME CONDITION...
  local name=$1
  shift
  if "$@"; then passes=$((passes + 1)); else echo "FAIL: $name"; fails=$((fails + 1)); fi
}
check_rejects() {  # check_rejects NAME MESSAGE COMMAND...: exit 2, and MESSAGE (a fixed string) on stderr
  local name=$1 message=$2
  shift 2
  "$@" > /dev/null 2> "$tmp/rejects.err"
  check "$name: exit 2" test $? -eq 2
  check "$name: the message says why" grep -qF -- "$message" "$tmp/rejects.err"
}
check_study_run() {  # check_study_run RC PREFIX: a bench study (relax_study.sh, prep_study.sh) run into
  # $res, its stderr in $tmp/study.err, exited with RC 0 and left one folder $res/PREFIX-<stamp>
  # (set as d) and no .part
  check "the study exits 0" test "$1" -eq 0
  [ "$1" -eq 0 ] || tail -20 "$tmp/study.err"
  local dirs=("$res"/"$2"-*)
  check "one study folder, named $2-<stamp>" test ${#dirs[@]} -eq 1 -a -d "${dirs[0]}"
  d=${dirs[0]}
  check "no .part folder left" bash -c "! ls -d '$res'/*.part 2>/dev/null"
}
check_study_interrupted() {  # check_study_interrupted LEFT PATTERN ARGS...: bench study $study run
  # from $tmp with ARGS, sent SIGTERM after 1.5 s (during its first preparation), exits non-zero,
  # leaves no granwave matching PATTERN running, and leaves LEFT entries in $res (those before it)
  local left=$1 pattern=$2
  shift 2
  (cd "$tmp" && exec bash "$study" "$@") > /dev/null 2>&1 &
  local pid=$! rc=0
  sleep 1.5
  kill -TERM $pid
  wait $pid || rc=$?
  check "an interrupted study exits non-zero" test $rc -ne 0
  check "an interrupted study stops its granwave too" bash -c "! pgrep -f -- '$pattern' > /dev/null"
  check "an interrupted study leaves no folder" test "$(ls -A "$res" | wc -l)" -eq "$left"
}
finish() {
  echo "$passes passed, $fails failed"
  test $fails -eq 0
}
