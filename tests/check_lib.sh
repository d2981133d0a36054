# Shared by the shell tests: a scratch directory removed on exit, `check NAME COMMAND...`
# counting passes and failures, and `finish` printing the closing line ctest's log shows.
# Usage: source tests/check_lib.sh  (after setting gw and src)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0 passes=0
check() {  # check NAME CONDITION...
  local name=$1
  shift
  if "$@"; then passes=$((passes + 1)); else echo "FAIL: $name"; fails=$((fails + 1)); fi
}
finish() {
  echo "$passes passed, $fails failed"
  test $fails -eq 0
}
