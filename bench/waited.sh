# Sourced by the bench scripts: a signal to the script (INT, TERM: a kill, a batch system's
# stop) stops the work it has started too. bash runs a script's EXIT trap and exits at once,
# but a foreground child runs on, orphaned, into folders that trap may have removed; so the
# scripts run their long work with `waited` (in the background, waited for), or name what
# they started in background themselves in `waited_pids`.
waited_pids=""
waited() {  # waited COMMAND...: run it, return its exit status
  "$@" &
  waited_pids=$!
  local rc=0
  wait "$waited_pids" || rc=$?
  waited_pids=""
  return "$rc"
}
stop_waited() {
  # shellcheck disable=SC2086  # pids, split on purpose
  [ -n "$waited_pids" ] && kill $waited_pids 2> /dev/null
  wait 2> /dev/null
  exit "$1"
}
trap 'stop_waited 130' INT
trap 'stop_waited 143' TERM
