# Shared by the shell tests: a scratch directory removed on exit, `check NAME COMMAND...`
# counting passes and failures, `check_rejects` for bad input, and `finish` printing the
# closing line ctest's log shows.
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
finish() {
  echo "$passes passed, $fails failed"
  test $fails -eq 0
}
