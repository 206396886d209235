#!/usr/bin/env bash
# Concurrency (issue 8, docs/reliability.md): one writer per run output and per sweep point.
# - a second `dilatancy-sim run` (or --resume) of an output being written is refused with exit
#   2 and one line naming the process that writes it, and changes nothing: the first run ends
#   bitwise equal to an uninterrupted one;
# - a lock left by a SIGKILLed run does not block the resume (the kernel dropped it);
# - runs sharing a packing folder make the packing once;
# - a hand-made run of a point a sweep is running is refused the same way;
# - two sweeps started together on one folder share the points: each point runs in exactly
#   one of them, once, and every point ends done.
# usage: lock_test.sh DILATANCY-SIM WORKDIR
set -u
tool=$1
work=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
started=$SECONDS


# --- two runs of one output -------------------------------------------------------------------
args=(run --quiet --set grains.N=60 --set box.Lx=6 --set run.duration=5
      --set run.checkpoint_interval=0.2 --set run.snapshot_dt=2)
mkdir ref one
"$tool" "${args[@]}" --out ref/run.h5 >/dev/null 2>ref.err
check "uninterrupted run: exit 0" test $? -eq 0

"$tool" "${args[@]}" --out one/run.h5 >/dev/null 2>first.err &
first=$!
check "the first run holds the lock and records its PID" wait_for 30 grep -qsx "$first" one/run.h5.lock
wait_for 30 test -e one/run.h5.checkpoint
expect_error "second run, --resume" "one/run.h5 is being written by process $first; wait for it to end or stop it" \
  "${args[@]}" --out one/run.h5 --resume
expect_error "second run, afresh" "one/run.h5 is being written by process $first" "${args[@]}" --out one/run.h5
wait $first
check "the first run ends normally (exit 0)" test $? -eq 0
check "... bitwise equal to the uninterrupted run: the refused runs changed nothing" \
  $py "$here/same_run.py" ref/run.h5 one/run.h5
check "... and removes its lock file" test ! -e one/run.h5.lock

# A SIGKILLed holder: its lock file stays, with its PID, but the lock is gone with it.
mkdir two
"$tool" "${args[@]}" --out two/run.h5 >/dev/null 2>&1 &
pid=$!
wait_for 30 test -e two/run.h5.checkpoint
kill -KILL $pid
wait $pid 2>/dev/null
check "a SIGKILLed run leaves its lock file" grep -qx "$pid" two/run.h5.lock
"$tool" "${args[@]}" --out two/run.h5 --resume >/dev/null 2>two.err
check "... which does not block the resume" test $? -eq 0
check "... which ends bitwise equal to the uninterrupted run" $py "$here/same_run.py" ref/run.h5 two/run.h5

# Three runs of one scene at U = 4, 8, 14 started together in one folder share its packing:
# one makes it, the others wait for its lock and reuse it.
mkdir shared
for U in 4 8 14; do
  "$tool" run --quiet --json --set grains.N=60 --set box.Lx=6 --set run.duration=0.5 \
    --set shear.U=$U --out shared/u$U.h5 >shared/u$U.json 2>shared/u$U.err &
done
wait
check "three runs sharing a packing: all complete, one made it, two reused it" $py -c "
import json
r = [json.load(open(f'shared/u{U}.json')) for U in (4, 8, 14)]
assert all(j['complete'] for j in r), r
assert sorted(j['prepared_reused'] for j in r) == [False, True, True], [j['prepared_reused'] for j in r]
"
check "... and leave no lock file" bash -c '! compgen -G "shared/prepared/*.lock" >/dev/null && ! compgen -G "shared/*.lock" >/dev/null'

# --- sweeps -----------------------------------------------------------------------------------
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
duration = 4.0
checkpoint_interval = 0.5
snapshot_dt = 2.0
EOF
names="U4_g10_hooke_s1 U14_g10_hooke_s1 U4_g30_hooke_s1 U14_g30_hooke_s1"

# A run by hand of a point the sweep is running: one point, long enough (about 5 s here) that
# it is still running when the hand run starts (a 4-time-unit point could end in between).
sed -e 's/^U = \[4, 14\]$/U = [4]/' -e 's/^gamma = \[10, 30\]$/gamma = [10]/' \
  -e 's/^duration = 4.0$/duration = 40.0/' sweep.toml >hand.toml
"$tool" sweep hand.toml --dir hand --jobs 1 --quiet >/dev/null 2>hand.err &
sweep_pid=$!
running_point() { compgen -G "hand/runs/*.h5.checkpoint" >/dev/null; }
check "the sweep starts a point" wait_for 60 running_point
point=$(ls hand/runs/*.h5.checkpoint | head -1)
point=${point%.checkpoint}
expect_error "a run by hand of a running sweep point" "$point is being written by process" \
  run hand/scene.toml --out "$point" --resume --quiet
wait $sweep_pid
check "... the sweep still ends with its point done (exit 0)" test $? -eq 0

# Two sweeps at once on one folder.
"$tool" sweep sweep.toml --dir both --jobs 1 --json --quiet >a.json 2>a.err &
a=$!
"$tool" sweep sweep.toml --dir both --jobs 1 --json --quiet >b.json 2>b.err &
b=$!
wait $a
rc_a=$?
wait $b
rc_b=$?
echo "  two sweeps: exit $rc_a and $rc_b"
check "two sweeps: neither failed (exit 0, or 1 for points left to the other)" \
  test "$rc_a" -le 1 -a "$rc_b" -le 1
"$tool" sweep sweep.toml --dir both --json --quiet >c.json 2>c.err
check "two sweeps: each point run in exactly one of them, once, and done" $py -c "
import csv, json
a, b, c = (json.load(open(f)) for f in ('a.json', 'b.json', 'c.json'))
ran_a = {p['name'] for p in a['points'] if p['ran_here']}
ran_b = {p['name'] for p in b['points'] if p['ran_here']}
print(f'  sweep A ran {sorted(ran_a)}, sweep B ran {sorted(ran_b)}')
assert not ran_a & ran_b and ran_a | ran_b == set('$names'.split()), (ran_a, ran_b)
assert c['done'] == 4 and not any(p['ran_here'] for p in c['points']), c
rows = list(csv.DictReader(open('both/manifest.tsv'), delimiter='\t'))
assert all(r['state'] == 'done' and r['attempts'] == '1' for r in rows), rows
"
check "two sweeps: one 'done' end in each point's log" bash -c '
for n in '"$names"'; do [ "$(grep -c "ended at .*: done," both/logs/$n.log)" -eq 1 ] || exit 1; done'

echo "lock: $((SECONDS - started)) s"
finish lock
