#!/usr/bin/env bash
# The overlap guard mid-run (SPEC §6, issue 8): a run whose overlaps grow beyond
# integrator.max_overlap stops at the first sample that sees it, with exit 3 and one line
# naming the overlap, the grain, the step and the time; it leaves its last checkpoint (before
# that step, at most one checkpoint interval back) and a .partial file of finite numbers that
# ends at that checkpoint, and no complete file. A resume stops again at the same step (the
# run is deterministic). The non-finite guard is tested by tests/cli/extreme_scenes_test.sh
# ("diverging run").
# usage: guard_test.sh DILATANCY-SIM WORKDIR
set -u
tool=$1
work=$2
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

# The kill test's scene; its grains overlap by more than 0.022 of a diameter once the piston's
# load P = 10 bears on a packing prepared at P0 = 0.1 (measured on the packing of the
# preparation in cell order: 0.02215 at step 100, 0.031 at step 1400, and no sample between
# above 0.023), so a limit of 0.023 (--force past the stability check, which expects 0.022 at
# impacts) is crossed early in the shear, well after the first checkpoint (a checkpoint every
# 500 steps, a sample every 100).
mkdir g
"$tool" run --quiet --force --set grains.N=60 --set box.Lx=6 --set run.duration=4 \
  --set run.checkpoint_interval=0.05 --set integrator.max_overlap=0.023 --out g/run.h5 >/dev/null 2>g.err
rc=$?
echo "  $(cat g.err)"
check "overlap guard: exit 3" test "$rc" -eq 3
check "overlap guard: one line naming the overlap, grain, step, time and limit" bash -c "
  [ \$(wc -l <g.err) -eq 1 ] &&
  grep -qE 'overlap [0-9.]+ of the smaller diameter at grain [0-9]+, step [0-9]+, t = [0-9.]+: beyond integrator.max_overlap = 0.023' g.err"
step=$(grep -oE 'step [0-9]+' g.err | grep -oE '[0-9]+')
check "overlap guard: stopped at a sample (every 100 steps)" test $((step % 100)) -eq 0
check "overlap guard: no complete file" test ! -e g/run.h5
check "overlap guard: the last checkpoint is within one interval before the step, the partial ends there, all finite" $py -c "
import h5py, numpy as np
step = $step
c = h5py.File('g/run.h5.checkpoint')['integers'].attrs
assert step - 500 <= c['step'] < step, (c['step'], step)
f = h5py.File('g/run.h5.partial')
steps = f['observables/delta/step'][()]
assert len(steps) == c['run_file/observables/delta'] and steps[-1] == c['step'], (steps[-1], c['step'])
bad = []
f.visititems(lambda n, o: bad.append(n) if isinstance(o, h5py.Dataset) and o.dtype.kind == 'f' and not np.all(np.isfinite(o[()])) else None)
assert not bad, bad
"
"$tool" run --quiet --force --set grains.N=60 --set box.Lx=6 --set run.duration=4 \
  --set run.checkpoint_interval=0.05 --set integrator.max_overlap=0.023 --out g/run.h5 --resume >/dev/null 2>g2.err
rc=$?
check "overlap guard: the resume stops again, at the same step" \
  bash -c "[ $rc -eq 3 ] && grep -q 'step $step,' g2.err"
finish guard
