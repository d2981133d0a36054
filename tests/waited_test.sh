#!/usr/bin/env bash
# bench/waited.sh: a signal to a script that sources it stops what the script waits for and
# everything that started in turn (a benchmark's LAMMPS run, /usr/bin/time's granwave), by
# `waited COMMAND` and by `waited_pids`; the script exits 143 on TERM and 130 on INT.
# Usage: waited_test.sh SOURCE_DIR
set -uo pipefail
src=$1
# shellcheck source=tests/check_lib.sh
source "$(dirname "$0")/check_lib.sh"

tag=$$$RANDOM  # names this test's sleeps among whatever else runs on the machine
running() { pgrep -f "sleep 100$1\$" > /dev/null; }
# trial NAME SIGNAL EXIT SLEEP SCRIPT_BODY: the body starts, through a child shell, a sleep
# of SLEEP seconds (a grandchild of the script); the script is signalled once it runs.
trial() {
  local name=$1 sig=$2 want=$3 s=$4 body=$5
  printf 'source %q\n%s\n' "$src/bench/waited.sh" "$body" > "$tmp/$name.sh"
  # Started in background, the script would ignore INT (as bash's background jobs do, and a
  # signal ignored at a shell's start cannot be trapped); a terminal's Ctrl-C reaches a
  # script in the foreground, so INT is restored to its default first.
  python3 -c 'import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); os.execvp("bash", ["bash", sys.argv[1]])' \
    "$tmp/$name.sh" &
  local pid=$!
  for _ in $(seq 100); do running "$s" && break; sleep 0.05; done
  check "$name: the grandchild started" running "$s"
  kill "-$sig" "$pid"
  local rc=0
  wait "$pid" || rc=$?
  check "$name: exit $want (got $rc)" test "$rc" -eq "$want"
  for _ in $(seq 40); do running "$s" || break; sleep 0.05; done
  check "$name: the grandchild stopped too" bash -c "! pgrep -f 'sleep 100$s\$' > /dev/null"
  pkill -f "sleep 100$s\$" 2> /dev/null || true  # not to leave it behind if the check failed
}
trial waited TERM 143 "1$tag" "waited bash -c 'sleep 1001$tag & wait'"
trial waited_int INT 130 "2$tag" "waited bash -c 'sleep 1002$tag & wait'"
# A wrapper started by the script itself, as bench/letter_run.sh starts /usr/bin/time.
trial waited_pids TERM 143 "3$tag" "bash -c 'sleep 1003$tag & wait' &
waited_pids=\$!
wait \"\$waited_pids\""
# The command's own exit status when no signal comes.
printf 'source %q\nwaited bash -c "exit 7"; echo "rc=$?"\n' "$src/bench/waited.sh" > "$tmp/rc.sh"
check "waited returns the command's exit status" test "$(bash "$tmp/rc.sh")" = rc=7
finish
