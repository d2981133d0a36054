# Sourced by the bench scripts: a signal to the script (INT, TERM: a kill, a batch system's
# stop) stops the work it has started too, with everything that work started in turn (a
# benchmark's running LAMMPS or granwave, /usr/bin/time's granwave). bash runs a script's
# EXIT trap and exits at once, but a foreground child runs on, orphaned, into folders that
# trap may have removed; so the scripts run their long work with `waited` (in the background,
# waited for), or name what they started in background themselves in `waited_pids`.
waited_pids=""
waited() {  # waited COMMAND...: run it, return its exit status
  "$@" &
  waited_pids=$!
  local rc=0
  wait "$waited_pids" || rc=$?
  waited_pids=""
  return "$rc"
}
waited_tree() {  # waited_tree PID: it and its descendants, parents first (from /proc, no procps)
  local c
  echo "$1"
  for c in $(cat /proc/"$1"/task/*/children 2> /dev/null); do waited_tree "$c"; done
}
stop_waited() {
  local p tree=""
  # Every descendant found before any is signalled: a child of a killed parent would be
  # reparented, and no longer found under it.
  for p in $waited_pids; do tree="$tree $(waited_tree "$p")"; done
  # shellcheck disable=SC2086  # pids, split on purpose
  [ -n "${tree// /}" ] && kill $tree 2> /dev/null
  wait 2> /dev/null
  exit "$1"
}
trap 'stop_waited 130' INT
trap 'stop_waited 143' TERM
