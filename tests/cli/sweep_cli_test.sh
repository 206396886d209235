#!/usr/bin/env bash
# End-to-end checks of `dilatancy-sim sweep` (docs/sweeps.md) on a 2x2 (U x gamma') sweep of a
# tiny scene (N = 60, Lx = 6, 10 time units: about 1.5 s a point):
# - bad sweep files and options are refused with exit 2 and one line naming key, value, expected;
# - an uninterrupted sweep on 2 jobs makes each packing once and reuses it for the other U;
# - a sweep stopped by SIGTERM (exit 130, points interrupted, not failed), then SIGKILLed with
#   all its children, then resumed, ends with every run file's delta series bitwise identical
#   to the uninterrupted sweep's, and no point done twice;
# - mpirun -np 2 shares the points between the ranks and gives the same files;
# - the Slurm job array: --slurm writes the script, which run with SLURM_ARRAY_TASK_ID set by
#   hand runs exactly that manifest row; --point K likewise;
# - a failed point keeps its reason and is retried only with --retry-failed;
# - every example sweep file is a valid sweep (--dry-run), the paper study with its 30 points.
# usage: sweep_cli_test.sh PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
work=$2
fit_tool=${3:-}   # dilatancy-fit, for the collected-table comparisons (skipped when absent)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
examples_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../examples" && pwd)"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
started=$SECONDS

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
duration = 10.0
checkpoint_interval = 1.0
snapshot_dt = 5.0
EOF
names="U4_g10_hooke_s1 U14_g10_hooke_s1 U4_g30_hooke_s1 U14_g30_hooke_s1"

# --- bad input ------------------------------------------------------------------------------
bad() { printf "$1" >bad.toml; }
bad '[sweep]\ngama = [10]\n'
expect_error "misspelt axis" "unknown key sweep.gama; did you mean sweep.gamma?" sweep bad.toml --dir refused
bad '[sweep]\nU = [4, -1]\n'
expect_error "negative U" "sweep.U in bad.toml [element 1] = -1: expected a finite number >= 0" sweep bad.toml --dir refused
bad '[sweep]\nU = [4, 4]\n'
expect_error "repeated U" "4 appears twice; expected distinct values" sweep bad.toml --dir refused
bad '[sweep]\nU = []\n'
expect_error "empty axis" "sweep.U in bad.toml = []: expected at least one value" sweep bad.toml --dir refused
bad '[sweep]\nseed = [1.5]\n'
expect_error "fractional seed" "sweep.seed in bad.toml = 1.5: expected an integer" sweep bad.toml --dir refused
bad '[sweep]\nlaw = "hook"\n'
expect_error "law typo" "\"hook\" is not a law; expected \"hooke\", \"hertz\" or \"hooke, hertz\" (did you mean \"hooke\"?)" sweep bad.toml --dir refused
bad '[sweep]\nscene = "missing.toml"\n'
expect_error "missing base scene" "missing.toml: no such configuration file" sweep bad.toml --dir refused
bad '[grain]\nN = 60\n'
expect_error "misspelt scene table" "unknown table [grain]; did you mean [grains]?" sweep bad.toml --dir refused
bad '[grains]\nN = -60\n'
expect_error "bad scene value" "grains.N in bad.toml = -60: expected an integer in [0, 10^7]" sweep bad.toml --dir refused
bad '[sweep]\ngamma = [3]\n[contact]\nrestitution = 0.5\n'
expect_error "point scene invalid" "point U = 14, law = hooke, gamma = 3, seed = 1: contact.gamma, contact.restitution" sweep bad.toml --dir refused
expect_error "no --dir" "--dir DIR is required" sweep sweep.toml
expect_error "bad --jobs" "--jobs 0: expected an integer in [1, 4096]" sweep sweep.toml --dir refused --jobs 0
expect_error "row out of range" "--point 4: expected a manifest row in [0, 3] (the sweep has 4 points)" sweep sweep.toml --dir refused --point 4
expect_error "slurm row without Slurm" "SLURM_ARRAY_TASK_ID is not set" sweep sweep.toml --dir refused --point slurm
check "refused sweeps write nothing" test ! -e refused

# --- dry run ----------------------------------------------------------------------------------
expect_ok "dry run" sweep sweep.toml --dir dry --dry-run
check "dry run lists the four points and writes nothing" \
  bash -c "[ \$(grep -c 'dilatancy-sim run' out.txt) -eq 4 ] && [ ! -e dry ]"

# Every example sweep file (a scene file with a [sweep] table) is a valid sweep: its points are
# listed and nothing runs.
for example in "$examples_dir"/*/*.toml; do
  grep -q '^\[sweep\]' "$example" || continue
  expect_ok "example ${example#"$examples_dir"/} dry run" sweep "$example" --dir example-dry --dry-run
done
check "the paper study lists its 30 points" \
  bash -c "\"$tool\" sweep \"$examples_dir/09_paper_study/sweep.toml\" --dir example-dry --dry-run | grep -c 'dilatancy-sim run' | grep -qx 30"
check "example dry runs write nothing" test ! -e example-dry

# --- the uninterrupted reference ------------------------------------------------------------------
"$tool" sweep sweep.toml --dir ref --jobs 2 --json >ref.json 2>ref.err
check "reference sweep: exit 0" test $? -eq 0
check "reference sweep: 4 done, each packing made once and reused by the other U" $py -c "
import json
r = json.load(open('ref.json'))
assert r['points_total'] == 4 and r['done'] == 4, r
packing = {p['name']: p['prepared'] for p in r['points']}
for g in ('10', '30'):
    assert packing['U4_g%s_hooke_s1' % g] == 'made' and packing['U14_g%s_hooke_s1' % g] == 'reused', packing
"
check "manifest lists every point done" $py -c "
import csv
rows = list(csv.DictReader(open('ref/manifest.tsv'), delimiter='\t'))
assert [r['name'] for r in rows] == '$names'.split() and all(r['state'] == 'done' for r in rows), rows
assert [r['row'] for r in rows] == ['0', '1', '2', '3'] and rows[1]['U'] == '14' and rows[2]['gamma'] == '30'
"

cat >compare.py <<'PY'
# compare.py A B [NAME ...]: the /observables/delta series of each run bitwise equal in A and B.
import sys, h5py
a, b, names = sys.argv[1], sys.argv[2], sys.argv[3:]
for n in names:
    x = h5py.File(f'{a}/runs/{n}.h5')['observables/delta/value'][()]
    y = h5py.File(f'{b}/runs/{n}.h5')['observables/delta/value'][()]
    assert len(x) == 1001 and x.tobytes() == y.tobytes(), (n, len(x), len(y))
PY

# --- interrupted, killed, resumed -------------------------------------------------------------------
has_checkpoint() { compgen -G "cut/runs/*.checkpoint" >/dev/null; }

# SIGTERM to the sweep alone: it forwards to the children, which checkpoint and exit 130.
"$tool" sweep sweep.toml --dir cut --jobs 2 >term.out 2>term.err &
pid=$!
check "a checkpoint appears" wait_for 60 has_checkpoint
kill -TERM $pid
wait $pid
check "SIGTERM: exit 130" test $? -eq 130
check "SIGTERM: running points interrupted, none failed" $py -c "
import csv
states = [r['state'] for r in csv.DictReader(open('cut/manifest.tsv'), delimiter='\t')]
assert 'interrupted' in states and 'failed' not in states and 'running' not in states, states
"

# SIGKILL to the sweep and all its children (its own process group), mid-way through a point.
setsid "$tool" sweep sweep.toml --dir cut --jobs 2 >kill.out 2>kill.err &
pid=$!
check "the resumed sweep starts points" wait_for 60 grep -q "start row" kill.err
# Soon after a point starts: a point here takes about 0.2 s, and after 0.5 s the resumed sweep
# had finished all four on session 19's host.
sleep 0.05
kill_group "$pid"
check "SIGKILL left a point unfinished" test "$(ls cut/runs/*.h5 2>/dev/null | wc -l)" -lt 4

"$tool" sweep sweep.toml --dir cut --json >resume.json 2>resume.err
check "resume: exit 0" test $? -eq 0
check "resume: 4 done, a point continued from its checkpoint" $py -c "
import json
r = json.load(open('resume.json'))
assert r['done'] == 4 and any(p['resumed'] for p in r['points']) and max(p['attempts'] for p in r['points']) >= 2, r
"
check "killed and resumed = uninterrupted, bitwise" $py compare.py ref cut $names
# The collected tables: the same rows, every number bit for bit (the file column names the
# run inside its own sweep directory, so it is the same too).
same_table() {  # same_table DIR_A DIR_B
  "$fit_tool" collect "$1" >/dev/null 2>"$1.collect.err" || return 1
  "$fit_tool" collect "$2" >/dev/null 2>"$2.collect.err" || return 1
  $py - "$1/collected.csv" "$2/collected.csv" <<'PYEOF'
import sys
a, b = (open(f).read().splitlines() for f in sys.argv[1:3])
print(f"  collected tables: {len(a) - 1} and {len(b) - 1} rows")
sys.exit(0 if a == b and len(a) == 5 else 1)
PYEOF
}
if [ -n "$fit_tool" ]; then
  check "killed and resumed: collected table = uninterrupted one" same_table ref cut
fi
# At most one: a point whose child finished just before the SIGKILL has its complete run file
# but no "ended" line of the killed sweep (it died before reaping), and the resumed sweep
# counts it done from that file (sweep_store.cpp) without running it again (seen under load).
check "no point done twice" bash -c '
for n in '"$names"'; do [ "$(grep -c "ended at .*: done," cut/logs/$n.log)" -le 1 ] || exit 1; done'
"$tool" sweep sweep.toml --dir cut --json >again.json 2>/dev/null
check "a finished sweep runs nothing again" $py -c "
import json
r = json.load(open('again.json'))
assert r['done'] == 4 and not any(p['ran_here'] for p in r['points']), r
"
printf '[sweep]\nU = [4, 15]\ngamma = [10, 30]\n[grains]\nN = 60\n[box]\nLx = 6.0\n' >other.toml
expect_error "another sweep in the same folder" "holds another sweep" sweep other.toml --dir cut

# --- MPI: two ranks share the points -------------------------------------------------------------
if command -v mpirun >/dev/null; then
  # Root is allowed here (CI runs as root); --oversubscribe lets 2 ranks start on 1 core too.
  OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    timeout 300 mpirun -np 2 --oversubscribe "$tool" sweep sweep.toml --dir mpi --quiet >mpi.out 2>mpi.err
  check "mpirun -np 2: exit 0" test $? -eq 0
  check "mpirun -np 2: rows shared round-robin by rank, each run once" $py -c "
import csv
rows = list(csv.DictReader(open('mpi/manifest.tsv'), delimiter='\t'))
assert all(r['state'] == 'done' and r['attempts'] == '1' for r in rows), rows
assert [r['rank'] for r in rows] == ['0', '1', '0', '1'], [r['rank'] for r in rows]
"
  check "mpirun -np 2 = local, bitwise" $py compare.py ref mpi $names
  if [ -n "$fit_tool" ]; then check "mpirun -np 2: collected table = local one" same_table ref mpi; fi
else
  fail "mpirun not found (scripts/setup installs openmpi-bin)"
fi

# --- Slurm job array, one row per task --------------------------------------------------------------
expect_ok "--slurm writes the job script" sweep sweep.toml --dir slurm --slurm
check "job array over the 4 rows" grep -q '^#SBATCH --array=0-3$' slurm/sweep.slurm
SLURM_ARRAY_TASK_ID=2 bash slurm/sweep.slurm --quiet >task2.out 2>task2.err
check "array task 2: exit 0" test $? -eq 0
check "array task 2 ran row 2 only" $py -c "
import csv
states = [r['state'] for r in csv.DictReader(open('slurm/manifest.tsv'), delimiter='\t')]
assert states == ['pending', 'pending', 'done', 'pending'], states
"
check "row 2 = the local sweep's, bitwise" $py compare.py ref slurm U4_g30_hooke_s1
expect_ok "--point 0" sweep sweep.toml --dir slurm --point 0 --quiet
SLURM_ARRAY_TASK_ID=2 "$tool" sweep sweep.toml --dir slurm --point slurm --json --quiet >task2b.json
check "a done row is not run again" $py -c "
import json
r = json.load(open('task2b.json'))
p = {q['row']: q for q in r['points']}
assert p[0]['state'] == 'done' and p[2]['attempts'] == 1 and not p[2]['ran_here'] and r['done'] == 2, r
"

# --- a failed point: reason kept, retried only on request ------------------------------------------
"$tool" sweep sweep.toml --dir fail --point 0 --quiet >/dev/null
echo "not a checkpoint" >fail/runs/U14_g10_hooke_s1.h5.checkpoint
"$tool" sweep sweep.toml --dir fail --point 1 --quiet --json >fail1.json
check "a failing point: exit 1" test $? -eq 1
check "failed with its exit code and last stderr line" $py -c "
import json
p = json.load(open('fail1.json'))['points'][1]
assert p['state'] == 'failed' and p['exit_code'] != 0 and p['reason'].startswith('exit ') and 'checkpoint' in p['reason'], p
"
"$tool" sweep sweep.toml --dir fail --point 1 --quiet --json >fail2.json
check "not retried without --retry-failed" $py -c "
import json
p = json.load(open('fail2.json'))['points'][1]
assert p['state'] == 'failed' and p['attempts'] == 1 and not p['ran_here'], p
"
rm fail/runs/U14_g10_hooke_s1.h5.checkpoint
expect_ok "--retry-failed" sweep sweep.toml --dir fail --point 1 --retry-failed --quiet
check "retried and done" bash -c "grep -P '^1\tU14_g10_hooke_s1\t.*\tdone\t2\t' fail/manifest.tsv >/dev/null"

echo "sweep_cli: $((SECONDS - started)) s"
finish sweep_cli
