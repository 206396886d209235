#!/usr/bin/env bash
# Crash safety (issue 8): SIGKILL at random moments, then resume, must end bit for bit where an
# uninterrupted run ends, and a killed process never leaves a file that looks complete.
# - run: `dilatancy-sim run --resume` on a tiny scene (N = 60, Lx = 6, 10 time units, a
#   checkpoint every 0.2) is SIGKILLed RUN_KILLS times after random delays; every kill lands
#   somewhere in the preparation, the shear, a flush, a checkpoint write or a resume. The final
#   file must equal the uninterrupted one (tests/cli/same_run.py: every dataset, every
#   attribute outside /provenance). If a round finishes before all its kills are spent, the
#   next round starts a fresh output, so the count of kills survived is always RUN_KILLS.
# - sweep: `dilatancy-sim sweep` of 2 x 2 points on 2 jobs, in its own process group, is
#   SIGKILLed with all its children SWEEP_KILLS times, resumed each time; then every point is
#   done, none was run to its end twice, every run file equals the uninterrupted sweep's, and
#   `dilatancy-fit collect` gives the same table.
# The delays come from bash's RANDOM seeded with KILL_SEED (printed; set it to replay a
# failure's sequence of delays, the moments themselves depend on the machine's load), scaled
# to the uninterrupted run's and sweep's wall times, so a loaded machine is attacked alike.
# usage: kill_resume_test.sh DILATANCY-SIM DILATANCY-FIT WORKDIR [RUN_KILLS [SWEEP_KILLS]]
set -u
tool=$1
fit_tool=$2
work=$3
run_kills=${4:-20}
sweep_kills=${5:-10}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
started=$SECONDS
seed=${KILL_SEED:-$(( $(date +%s) % 100000 ))}
RANDOM=$seed
echo "KILL_SEED=$seed (set it to replay this sequence of delays)"

# random_delay LO_MS HI_MS: a "S.mmm" delay drawn uniformly from [LO, HI) milliseconds.
random_delay() {
  local ms=$(( $1 + (RANDOM * 32768 + RANDOM) % ($2 - $1) ))
  printf '%d.%03d' $((ms / 1000)) $((ms % 1000))
}
# What a killed run left, for the log: p(repared) P(artial) F(lush copy) C(heckpoint)
# T(mp checkpoint) D(one: the complete file).
leftovers() {  # leftovers DIR/run.h5
  local f=$1 s=""
  compgen -G "$(dirname "$f")/prepared/*.h5" >/dev/null && s+=p || s+=-
  for x in .partial:P .partial.flush:F .checkpoint:C .checkpoint.tmp:T :D; do
    [ -e "$f${x%%:*}" ] && s+=${x##*:} || s+=-
  done
  echo "$s"
}
# A file under its final name must be complete (complete = 1); anything else must be absent.
final_is_complete_or_absent() {  # FILE
  [ ! -e "$1" ] || $py -c "import h5py, sys; sys.exit(0 if h5py.File('$1')['/'].attrs['complete'] == 1 else 1)"
}

# --- run ------------------------------------------------------------------------------------
run_args=(run --quiet --set grains.N=60 --set box.Lx=6 --set run.duration=10
          --set run.checkpoint_interval=0.2 --set run.snapshot_dt=2)
mkdir ref
t0=$(date +%s%N)
"$tool" "${run_args[@]}" --out ref/run.h5 >/dev/null 2>ref.err
check "uninterrupted run: exit 0" test $? -eq 0
ref_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
# The delays scale with the machine's speed now (a loaded machine is several times slower):
# up to a quarter of an uninterrupted run, at least 600 ms, so that kills land in the
# preparation (the first ~10%), the shear, and its end, and each round takes several.
run_max_ms=$(( ref_ms / 4 > 600 ? ref_ms / 4 : 600 ))
echo "uninterrupted run: $ref_ms ms; kill delays 30-$run_max_ms ms"
declare -A left_counts=()

landed=0 round=0 resumes_failed=0 looked_complete=0
t0=$(date +%s%N)
while [ "$landed" -lt "$run_kills" ]; do
  round=$((round + 1))
  # Every round but the last should take several kills; a round without any means the runs
  # end before the first delay, and the test would not attack anything.
  [ "$round" -gt "$run_kills" ] && { fail "run: only $landed kills landed in $run_kills rounds (the runs end too soon)"; break; }
  dir=cut$round
  mkdir "$dir"
  while :; do
    delay=$(random_delay 30 "$run_max_ms")
    "$tool" "${run_args[@]}" --out "$dir/run.h5" --resume >/dev/null 2>>"$dir/err.txt" &
    pid=$!
    sleep "$delay"
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    rc=$?
    if [ "$rc" -eq 137 ]; then
      landed=$((landed + 1))
      left=$(leftovers "$dir/run.h5")
      left_counts[$left]=$(( ${left_counts[$left]:-0} + 1 ))
      echo "  run kill $landed (round $round) after $delay s: left $left"
      final_is_complete_or_absent "$dir/run.h5" || looked_complete=$((looked_complete + 1))
      [ "$landed" -ge "$run_kills" ] && break
    elif [ "$rc" -eq 0 ]; then
      break  # finished before the kill: this round is over
      else
      resumes_failed=$((resumes_failed + 1))
      echo "  round $round: exit $rc: $(tail -1 "$dir/err.txt")"
      break
    fi
  done
  # Finish the round uninterrupted (nothing to do if it finished already).
  "$tool" "${run_args[@]}" --out "$dir/run.h5" --resume >/dev/null 2>>"$dir/err.txt"
  check "round $round: the last resume exits 0" test $? -eq 0
  check "round $round: complete, no partial or checkpoint left" \
    test -e "$dir/run.h5" -a ! -e "$dir/run.h5.partial" -a ! -e "$dir/run.h5.checkpoint"
  check "round $round: bitwise identical to the uninterrupted run" $py "$here/same_run.py" ref/run.h5 "$dir/run.h5"
done
check "no killed run left a complete-looking file that is not complete" test "$looked_complete" -eq 0
check "no resume refused its files" test "$resumes_failed" -eq 0
echo "run: $landed SIGKILLs survived in $round round(s), $(( ($(date +%s%N) - t0) / 1000000000 )) s"
for k in "${!left_counts[@]}"; do echo "  ${left_counts[$k]} kill(s) left $k"; done | sort -k4
check "some run kills landed after the packing was made" bash -c "
  for k in ${!left_counts[*]}; do [[ \$k == p* ]] && exit 0; done; exit 1"

# --- sweep ----------------------------------------------------------------------------------
cat >sweep.toml <<'EOF'
[sweep]
U = [4, 14]
gamma = [10, 30]
seed = [1]

[grains]
N = 60
[box]
Lx = 6.0
[run]
duration = 5.0
checkpoint_interval = 0.5
snapshot_dt = 2.5
EOF
names="U4_g10_hooke_s1 U14_g10_hooke_s1 U4_g30_hooke_s1 U14_g30_hooke_s1"
t0=$(date +%s%N)
"$tool" sweep sweep.toml --dir sweep_ref --jobs 2 --quiet >/dev/null 2>sweep_ref.err
check "uninterrupted sweep: exit 0" test $? -eq 0
sweep_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
# Delays within the uninterrupted sweep's own time (80 % of it), so that on a fast machine the
# kills land before the sweep ends rather than after.
sweep_max_ms=$(( sweep_ms * 4 / 5 > 100 ? sweep_ms * 4 / 5 : 100 ))
echo "uninterrupted sweep: $sweep_ms ms; kill delays 50-$sweep_max_ms ms"

sweep_landed=0 sweep_rounds=0
t0=$SECONDS
while [ "$sweep_landed" -lt "$sweep_kills" ]; do
  sweep_rounds=$((sweep_rounds + 1))
  # Each round kills until a sweep ends by itself; allow three rounds per kill asked for.
  [ "$sweep_rounds" -gt $((3 * sweep_kills)) ] && {
    sweep_rounds=$((sweep_rounds - 1))  # no folder for this round: check only the rounds run
    fail "sweep: only $sweep_landed kills landed in $sweep_rounds rounds"
    break
  }
  dir=sweep_cut$sweep_rounds
  while :; do
    delay=$(random_delay 50 "$sweep_max_ms")
    # Its own session and process group, so one kill reaches the sweep and all its children.
    setsid "$tool" sweep sweep.toml --dir "$dir" --jobs 2 --quiet >/dev/null 2>>"$dir.err" &
    pid=$!
    sleep "$delay"
    kill_group "$pid"
    rc=$?
    if [ "$rc" -eq 137 ]; then
      sweep_landed=$((sweep_landed + 1))
      done_now=$(ls "$dir"/runs/*.h5 2>/dev/null | wc -l)
      echo "  sweep kill $sweep_landed (round $sweep_rounds) after $delay s: $done_now of 4 points done"
      for n in $names; do
        final_is_complete_or_absent "$dir/runs/$n.h5" || looked_complete=$((looked_complete + 1))
      done
      [ "$sweep_landed" -ge "$sweep_kills" ] && break
    else
      [ "$rc" -ne 0 ] && echo "  sweep round $sweep_rounds: exit $rc: $(tail -1 "$dir.err")"
      break
    fi
  done
  # Let the children of the killed group die before the resume looks at the locks.
  sleep 0.2
  "$tool" sweep sweep.toml --dir "$dir" --json --quiet >"$dir.json" 2>>"$dir.err"
  check "sweep round $sweep_rounds: the resume exits 0" test $? -eq 0
  check "sweep round $sweep_rounds: every point done in the manifest" $py -c "
import csv, json
rows = list(csv.DictReader(open('$dir/manifest.tsv'), delimiter='\t'))
assert [r['name'] for r in rows] == '$names'.split() and all(r['state'] == 'done' for r in rows), rows
assert json.load(open('$dir.json'))['done'] == 4
"
  # Done twice = a point started again after an attempt that ended done. Each attempt's log
  # starts with '# attempt N at' and, when its sweep lived to see it end, ends with
  # '# attempt N ended at ...: STATE'.
  check "sweep round $sweep_rounds: no point run to its end twice" bash -c '
for n in '"$names"'; do
  awk "/^# attempt [0-9]+ ended at .*: done,/ { done++ } /^# attempt [0-9]+ at / { if (done) again++ }
       END { exit (done > 1 || again > 0) }" '"$dir"'/logs/$n.log || { echo "  $n: run again after done"; exit 1; }
done'
  for n in $names; do
    check "sweep round $sweep_rounds: $n bitwise identical" $py "$here/same_run.py" "sweep_ref/runs/$n.h5" "$dir/runs/$n.h5"
  done
  "$fit_tool" collect "$dir" >/dev/null 2>"$dir.collect.err"
  check "sweep round $sweep_rounds: collect exits 0" test $? -eq 0
done
"$fit_tool" collect sweep_ref >/dev/null 2>sweep_ref.collect.err
for r in $(seq 1 "$sweep_rounds"); do
  check "sweep round $r: collected table = the uninterrupted one" cmp -s sweep_ref/collected.csv "sweep_cut$r/collected.csv"
done
check "no killed sweep left a complete-looking file that is not complete" test "$looked_complete" -eq 0
echo "sweep: $sweep_landed SIGKILLs (sweep + children) survived in $sweep_rounds round(s), $((SECONDS - t0)) s"
echo "kill_resume: $((SECONDS - started)) s"
finish kill_resume
