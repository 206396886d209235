# Shared by the end-to-end scripts: counters and the three kinds of check. Source it after
# setting `tool` (the binary under test) and changing into the work folder.
# The scripts close with the plain line "NAME: N passed, M failed" (finish).
passed=0
failed=0
py=/usr/bin/python3

pass() { passed=$((passed + 1)); }
fail() { failed=$((failed + 1)); echo "FAIL ($1)"; }
check() { local what=$1; shift; if "$@"; then pass; else fail "$what"; fi; }

# expect_error "description" "message fragment" args...: exit 2 and one line containing it.
expect_error() {
  local what=$1 fragment=$2
  shift 2
  local err rc
  err=$("$tool" "$@" 2>&1 >/dev/null)
  rc=$?
  if [ "$rc" -eq 2 ] && [[ "$err" == *"$fragment"* ]] && [ "$(printf '%s\n' "$err" | wc -l)" -eq 1 ]; then
    pass
  else
    fail "$what: exit $rc, message: $err (wanted exit 2 and '$fragment')"
  fi
}

# expect_ok "description" args...: exit 0; stdout in out.txt, stderr in err.txt.
expect_ok() {
  local what=$1
  shift
  if "$tool" "$@" >out.txt 2>err.txt; then pass; else fail "$what: exit $?: $(cat err.txt)"; fi
}

# wait_for SECONDS COMMAND...: poll until the command succeeds. Kill tests wait for a checkpoint
# this way instead of sleeping a fixed time, which is too short under ASan or on a loaded machine.
wait_for() {
  local limit=$((SECONDS + $1))
  shift
  until "$@"; do
    [ $SECONDS -ge $limit ] && return 1
    sleep 0.05
  done
}

# kill_group PID: SIGKILL to the process group of PID, started with `setsid` (so the group is
# PID's own): the tool and every child it forked, one between fork and exec included, which a
# kill by name would miss. Waits until none of them is left, so that a rerun never meets a
# survivor holding a lock; returns the exit status of PID (137 when the kill landed).
kill_group() {
  local pid=$1 group rc
  group=$(ps -o pgid= "$pid" 2>/dev/null | tr -d ' ')
  if [ "$group" = "$pid" ]; then kill -KILL -- -"$group" 2>/dev/null; else kill -KILL "$pid" 2>/dev/null; fi
  wait "$pid" 2>/dev/null
  rc=$?
  if [ "$group" = "$pid" ]; then wait_for 30 bash -c "! pgrep -g $group >/dev/null"; fi
  return "$rc"
}

finish() {  # finish NAME
  echo "$1: $passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
