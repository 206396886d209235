#!/usr/bin/env bash
# [sweep] refine: automatic refinement of the U grid near U_c (docs/sweeps.md), end to end on
# the tiny scene of the sweep test (N = 60, Lx = 6, 10 time units, about 2 s a point):
# - a 2-point sweep with refine = 2 runs two sub-sweeps refine-1/ and refine-2/ whose U are
#   fit::suggest_refinement's for the U_c collected before each round (recomputed here from
#   dilatancy-fit collect of the same runs), each with its request.tsv;
# - the refinement points reuse the base sweep's packing (no packing is made in refine-*/);
# - `dilatancy-fit collect DIR` takes every round's runs into one table;
# - a sweep SIGKILLed during round 1 and rerun ends with the same request files and the same
#   collected table as the uninterrupted one, and no point done twice;
# - --point K with refine says that refinement runs in a local sweep only;
# - sweep --force passes --force to every point's run and into the Slurm script.
# usage: refine_cli_test.sh PATH/TO/dilatancy-sim PATH/TO/dilatancy-fit WORKDIR
set -u
tool=$1
fit_tool=$2
work=$3
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

cat >sweep.toml <<'TOML'
[sweep]
U = [2, 10]
gamma = [10]
refine = 2
[grains]
N = 60
[box]
Lx = 6.0
[run]
duration = 10.0
checkpoint_interval = 1.0
snapshot_dt = 5.0
TOML

printf '[sweep]\nU = [2, 10]\nrefine = 11\n' >bad.toml
expect_error "too many rounds" "sweep.refine in bad.toml = 11: expected an integer in [0, 10]" sweep bad.toml --dir refused

expect_ok "sweep with 2 refinement rounds" sweep sweep.toml --dir ref
check "two rounds ran, each with its request" test -s ref/refine-1/request.tsv -a -s ref/refine-2/request.tsv
check "no packing made in the rounds" test -z "$(find ref/refine-1 ref/refine-2 -name 'prepared-*.h5')"
check "every round's 3 points done" $py -c "
import csv
for r in (1, 2):
    rows = list(csv.DictReader(open(f'ref/refine-{r}/manifest.tsv'), delimiter='\t'))
    assert len(rows) == 3 and all(p['state'] == 'done' for p in rows), rows
"

# Round 2's U are what suggest_refinement gives for the U_c of the base + round-1 runs: collect
# a copy holding only those and compare with the request (three significant digits).
mkdir -p upto1 && cp -r ref/runs ref/points.tsv ref/manifest.tsv upto1/ && mkdir -p upto1/refine-1 && cp -r ref/refine-1/runs upto1/refine-1/
"$fit_tool" collect upto1 --json --suggest-refinement >upto1.json 2>/dev/null
check "round 2 = suggest_refinement after round 1" $py - <<'PY'
import json
j = json.load(open('upto1.json'))
suggested = j['uc'][0]['refinement']
line = [l for l in open('ref/refine-2/request.tsv') if not l.startswith('#')][0].split('\t')
assert line[0] == 'hooke' and float(line[1]) == 10, line
assert [float(u) for u in line[2].split(',')] == suggested, (line, suggested)
PY

"$fit_tool" collect ref --json >ref_collect.json 2>/dev/null
check "collect takes every round: 2 + 3 + 3 rows, U_c bracketed" $py - <<'PY'
import json
j = json.load(open('ref_collect.json'))
assert j['rows'] == 8, j['rows']
uc = j['uc'][0]
assert uc['bracketed'] and uc['U_below'] < uc['U_c'] < uc['U_above'], uc
# The rounds narrowed the bracket from [2, 10] (width 8) to below a quarter of it.
assert uc['U_above'] - uc['U_below'] < 2.0, uc
PY

# --- killed during round 1, rerun -----------------------------------------------------------
# Its own process group (setsid), so that the kill reaches every point's run too.
setsid "$tool" sweep sweep.toml --dir cut --quiet >/dev/null 2>&1 &
pid=$!
# Kill as soon as round 1 starts: its 3 points take a second or more even on a fast machine.
wait_for 60 test -e cut/refine-1/manifest.tsv
sleep 0.2
kill_group "$pid"
check "the kill landed during round 1" test -e cut/refine-1/request.tsv -a ! -e cut/refine-2
"$tool" sweep sweep.toml --dir cut --quiet >/dev/null 2>&1
check "rerun finished both rounds" test -s cut/refine-2/request.tsv
check "same requests as uninterrupted" bash -c "cmp -s ref/refine-1/request.tsv cut/refine-1/request.tsv && cmp -s ref/refine-2/request.tsv cut/refine-2/request.tsv"
"$fit_tool" collect cut --json >cut_collect.json 2>/dev/null
check "same collected table and U_c" $py - <<'PY'
import json
a, b = json.load(open('ref_collect.json')), json.load(open('cut_collect.json'))
strip = lambda p: {k: v for k, v in p.items() if k not in ('file',)}
assert [strip(p) for p in a['points']] == [strip(p) for p in b['points']], 'points differ'
assert a['uc'] == b['uc'], (a['uc'], b['uc'])
PY
# At most once: a point whose run had finished when the kill hit its sweep has no "done" line of
# its own; the rerun finds the complete file and marks it done without running it again.
check "no point done twice" bash -c 'for log in cut/logs/*.log cut/refine-*/logs/*.log; do
  [ "$(grep -c "ended at .*: done," "$log")" -le 1 ] || { echo "$log"; exit 1; }; done' 

expect_ok "--point with refine" sweep sweep.toml --dir ref --point 0
check "--point says refinement is local only" grep -q "refinement runs in a local sweep only" err.txt
# --force reaches every point's run (and the Slurm script), and only with the flag.
expect_ok "dry run with --force" sweep sweep.toml --dir forced --dry-run --force
check "--force in every child command" bash -c "[ \$(grep -c 'dilatancy-sim run .* --force' out.txt) -eq 2 ]"
expect_ok "dry run without" sweep sweep.toml --dir forced --dry-run
check "no --force without the flag" bash -c "! grep -q -- '--force' out.txt"
expect_ok "slurm script with --force" sweep sweep.toml --dir forced --slurm --force
check "the Slurm script passes --force" grep -q -- "--point \"\${SLURM_ARRAY_TASK_ID}\" --force" forced/sweep.slurm
finish refine_cli_test
