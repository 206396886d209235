#!/usr/bin/env bash
# The hysteresis protocol, shear.ramp (docs/hysteresis.md), end to end on a tiny scene
# (N = 60, Lx = 6; U = 2, 6, 10, 6, 2 for 4 time units each: about 2 s a run):
# - bad ramps are refused with exit 2 and one line naming the key, the value and what is expected;
# - U follows the ramp exactly: the shear_U series holds plateau k's value from step k L + 1 to
#   (k + 1) L;
# - each plateau's <delta> and error in /ramp equal those recomputed here from the delta series
#   (its second half, 10 blocks), and the text and JSON outputs say the same;
# - a run SIGKILLed at several moments (checkpoints fall on the plateau boundaries too) and
#   resumed ends bitwise identical to the uninterrupted one;
# - a scene without ramp writes neither /ramp nor shear_U (so earlier files are unchanged).
# - dilatancy-fit reduce warns that a ramp run mixes its plateaus; collect skips it with the
#   reason (it is not one point of a U grid).
# usage: ramp_cli_test.sh PATH/TO/dilatancy-sim WORKDIR PATH/TO/dilatancy-fit
set -u
tool=$1
work=$2
fit_tool=$3
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

cat >ramp.toml <<'TOML'
[grains]
N = 60
[box]
Lx = 6.0
[shear]
U = 2.0
ramp = [2, 6, 10, 6, 2]
[run]
duration = 20.0
checkpoint_interval = 1.0
snapshot_dt = 5.0
TOML

# --- bad input ------------------------------------------------------------------------------
expect_error "ramp not starting at U" "shear.ramp starts at 2 but shear.U = 3: expected shear.U = 2" \
  run ramp.toml --set shear.U=3 --out x.h5
expect_error "negative plateau" "shear.ramp = -1: expected a finite number >= 0" \
  run ramp.toml --set "shear.ramp=[2,-1]" --out x.h5
expect_error "plateaus too short" "each holds 2 samples; expected at least 4" \
  run ramp.toml --set run.duration=0.1 --out x.h5
expect_error "ramp without piston" "shear.ramp is set and walls.top = false" \
  run ramp.toml --set walls.top=false --set prepare.enabled=false --out x.h5
check "refused runs left no file" test ! -e x.h5 -a ! -e x.h5.partial

# --- one uninterrupted run ------------------------------------------------------------------
expect_ok "ramp run" run ramp.toml --out ref.h5 --json --quiet
cp out.txt ref.json
"$tool" run ramp.toml --out text.h5 >text.txt 2>/dev/null
check "text output lists the plateaus and the branch differences" bash -c \
  "grep -q 'shear.ramp: <delta> over each plateau' text.txt && grep -c '  down  ' text.txt | grep -qx 2 \
   && grep -q 'U = 6: down - up = ' text.txt && grep -q 'U = 2: down - up = ' text.txt"

check "U follows the ramp, /ramp matches the delta series, JSON agrees" $py - <<'PY'
import json, h5py, numpy as np
f = h5py.File('ref.h5'); j = json.load(open('ref.json'))
ramp = [2, 6, 10, 6, 2]
dt = 1e-4; total = round(20.0 / dt); L = total // len(ramp)
U = f['observables/shear_U']; step = U['step'][()]; u = U['value'][()]
assert step[0] == 0 and u[0] == 2, (step[0], u[0])
for k, value in enumerate(ramp):   # sample at step s is the state after plateau_of(s - 1)'s step
    inside = (step > k * L) & (step <= (k + 1) * L)
    assert inside.any() and np.all(u[inside] == value), (k, np.unique(u[inside]))
r = f['ramp']
assert list(r['U'][()]) == ramp and list(r['direction'][()]) == [0, 1, 1, -1, -1], (r['U'][()], r['direction'][()])
d = f['observables/delta']; ds, dv = d['step'][()], d['value'][()]
for k in range(len(ramp)):
    start, end = k * L, (k + 1) * L
    window = dv[(2 * (ds - start) > end - start) & (ds <= end)]
    blocks = window[: len(window) // 10 * 10].reshape(10, -1).mean(axis=1)
    mean = window.mean(); err = np.sqrt(((blocks - mean) ** 2).sum() / (10 * 9))
    # The engine sums in the same order; 1e-12 allows for numpy's pairwise summation.
    assert abs(r['mean_delta'][k] - mean) <= 1e-12 * max(1, abs(mean)), (k, r['mean_delta'][k], mean)
    assert abs(r['mean_delta_error'][k] - err) <= 1e-9 * max(1e-6, err), (k, r['mean_delta_error'][k], err)
    assert r['samples'][k] == len(window) == 200, (k, r['samples'][k], len(window))
    assert abs(r['t_start'][k] - start * dt) < 1e-9 and abs(r['t_end'][k] - end * dt) < 1e-9
    assert abs(j['ramp'][k]['mean_delta'] - r['mean_delta'][k]) <= 1e-12 * abs(mean)
assert [(h['U'], h['up_plateau'], h['down_plateau']) for h in j['hysteresis']] == [(6, 1, 3), (2, 0, 4)], j['hysteresis']
h = j['hysteresis'][0]
assert abs(h['difference'] - (r['mean_delta'][3] - r['mean_delta'][1])) < 1e-12
# Faster shear dilates more: on the way up <delta> grows with U (the scene's dilation is many
# errors apart between U = 2, 6, 10, so this is not a coin toss).
m = r['mean_delta'][()]
assert m[0] < m[1] < m[2] and m[2] > m[3] > m[4], m
PY

# --- kill and resume --------------------------------------------------------------------------
kills=0
for delay in 0.3 0.7 1.1 1.6; do
  resume=()
  [ -e cut.h5.checkpoint ] && resume=(--resume)
  "$tool" run ramp.toml --quiet --out cut.h5 "${resume[@]}" >/dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -KILL "$pid" 2>/dev/null && kills=$((kills + 1))
  wait "$pid" 2>/dev/null
done
"$tool" run ramp.toml --quiet --out cut.h5 --resume >/dev/null 2>&1
check "some kills landed mid-run ($kills)" test "$kills" -ge 1
check "SIGKILL x$kills + resume: bitwise identical, /ramp included" $py - <<'PY'
import h5py
a, b = h5py.File('ref.h5'), h5py.File('cut.h5')
names = []
a.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
bad = [n for n in names if n not in b or a[n][()].tobytes() != b[n][()].tobytes()]
assert not bad and 'ramp/mean_delta' in names, bad
PY

# --- no ramp, no ramp output ------------------------------------------------------------------
expect_ok "constant U" run ramp.toml --set "shear.ramp=[]" --out flat.h5 --json --quiet
check "no /ramp, no shear_U, no ramp in the JSON" $py -c "
import h5py, json
f = h5py.File('flat.h5'); j = json.load(open('out.txt'))
assert 'ramp' not in f and 'shear_U' not in f['observables'] and 'ramp' not in j
"
# --- the fitting side ----------------------------------------------------------------------
check "reduce warns that the plateaus mix" bash -c "'$fit_tool' reduce ref.h5 2>&1 | grep -q 'a shear.ramp run: U changes during it'"
mkdir -p sweep_like && cp ref.h5 flat.h5 sweep_like/
check "collect skips the ramp run, keeps the other" bash -c "'$fit_tool' collect sweep_like --json 2>/dev/null | $py -c \"
import json, sys
j = json.load(sys.stdin)
assert j['rows'] == 1 and j['skipped'][0]['file'] == 'ref.h5' and 'shear.ramp run' in j['skipped'][0]['reason'], j['skipped']
\""
finish ramp_cli_test
