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

finish() {  # finish NAME
  echo "$1: $passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
