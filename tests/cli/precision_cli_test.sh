#!/usr/bin/env bash
# End-to-end check of `dilatancy-sim precision --quick` (the work-precision study, SPEC §6) on a
# small sheared scene (N = 120, Lx = 6: about 10 s): bad input is refused with exit 2 and one
# line; the three files are written with units and provenance and no non-finite number; the
# JSON parses; the observed orders are those docs/numerics.md explains.
# usage: precision_cli_test.sh PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
work=$2
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

# --- bad input --------------------------------------------------------------------------
expect_error "missing --out" "precision: --out DIR is required" precision --quick
expect_error "misspelt flag" "--quik" precision --quik --out x
expect_error "no piston" "needs a sheared scene with a free piston" precision --set walls.top=false --set prepare.enabled=false --out x
expect_error "fixed piston" "piston.motion = \"fixed\"" precision --set piston.motion=fixed --out x
check "nothing written by refused runs" test ! -e x/precision.h5

# --- the quick study ----------------------------------------------------------------------
printf '[grains]\nN = 120\n[box]\nLx = 6.0\n' >small.toml
if "$tool" precision small.toml --quick --out q --json >q.json 2>q.err; then pass; else fail "precision --quick: $(tail -3 q.err)"; fi
check "three files" test -s q/precision.h5 -a -s q/precision.md -a -s q/precision.png
check "no partial files left" test -z "$(find q -maxdepth 1 -name '*.partial')"
check "markdown tables" grep -q "^| tier | case | stepper | piston | error | observed | nominal" q/precision.md
check "markdown: McLachlan refused with damping" grep -q "n/a: cannot carry velocity-dependent damping" q/precision.md

check "HDF5: provenance, units, every number finite" $py -c "
import h5py, numpy as np
f = h5py.File('q/precision.h5')
for key in ('dilatancy_version', 'git_hash', 'command_line', 'scene_toml', 'schema'):
    assert key in f.attrs, key
assert f.attrs['schema'] in (b'dilatancy.precision/1', 'dilatancy.precision/1')
assert 'N = 120' in (f.attrs['scene_toml'].decode() if isinstance(f.attrs['scene_toml'], bytes) else f.attrs['scene_toml'])
for group in ('restitution', 'trajectory', 'trajectory/chaos', 'long_runs', 'orders', 'statistics'):
    assert group in f, group
bad = []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset):
        if 'unit' not in obj.attrs or 'description' not in obj.attrs:
            bad.append(name + ': no unit/description')
        if obj.dtype.kind == 'f' and not np.all(np.isfinite(obj[()])):
            bad.append(name + ': non-finite')
f.visititems(visit)
assert not bad, bad
"

# Observed orders (tier 1 is independent of the scene: 32 contact phases, Δt = 4e-4 … 2.5e-5).
# Measured: γ' = 0: HS = VV = 1.98 (second order: the force is continuous), RK4 1.96 and
# McLachlan 1.98 — the kink of the force at contact onset caps every fixed-step scheme at 2,
# far below their nominal 4; γ' = 100: HS 1.05, VV 0.93 (the dashpot's jump: first order).
# Bounds ±0.3 around 2 and 1: the worst-of-phases error scatters by ~±0.2 in the local slopes.
# Tier 2 (one sheared state, three Δt, max over grains): elastic HS measured 2.0–2.4, damped
# 1.6–1.7 on the small and the default scene, and 2.87 / 1.40 on the small one once the unit
# normals changed in their last bits (session 7: round-off alone moves this statistic by ~0.7;
# the rms over grains moved 2.02 -> 2.22); bounds are wide because one state's max-over-grains
# error is a noisy statistic, but still exclude "no convergence" (< 0.8) and nominal 4.
check "JSON: observed orders" $py -c "
import json
d = json.load(open('q.json'))
o = {(r['tier'], r['group'], r['stepper'], r['piston'], r['quantity']): r['observed'] for r in d['orders']}
def near(key, lo, hi):
    assert lo <= o[key] <= hi, (key, o[key])
for s in ('half_step_verlet', 'velocity_verlet'):
    near(('1', \"gamma'=0\", s, '-', 'restitution'), 1.7, 2.3)
    near(('1', \"gamma'=100\", s, '-', 'restitution'), 0.7, 1.35)
for s in ('runge_kutta4', 'mclachlan'):
    near(('1', \"gamma'=0\", s, '-', 'restitution'), 1.6, 2.5)
near(('2', 'elastic', 'half_step_verlet', 'explicit', 'position'), 1.5, 3.3)
near(('2', 'damped', 'half_step_verlet', 'explicit', 'position'), 0.8, 2.3)
# dopri5 follows its tolerance in tier 1 (γ' = 0), if loosely: the worst contact phase is
# 100-1000 times its tolerance (the force's kink fools the error estimate); measured 1.6e-2 at
# 1e-4 and 1.5e-7 at 1e-10.
errors = sorted((r['tolerance'], r['error_max']) for r in d['restitution'] if r['stepper'] == 'dopri5' and r['gamma'] == 0)
assert errors[0][1] < 1e-6 and errors[0][1] < 1e-3 * errors[-1][1], errors
assert d['horizon'] > 0 and d['amplification_at_horizon'] >= 1
"
check "JSON: long runs and statistics" $py -c "
import json
d = json.load(open('q.json'))
runs = d['long_runs']
assert {(r['stepper'], r['piston']) for r in runs} == {('half_step_verlet', 'explicit'),
       ('velocity_verlet', 'explicit'), ('half_step_verlet', 'sundials')}, runs
hs = [r for r in runs if r['stepper'] == 'half_step_verlet' and r['piston'] == 'explicit' and r['dt'] == 1e-4][0]
assert abs(hs['relative_residual']) < 1e-2, hs   # measured 1e-3 (docs/numerics.md: 8.5e-4 at dt = 1e-4)
s = d['statistics']
assert s['available'] and s['mean_delta_error'] > 0 and s['run_length_needed']['0.01'] > s['run_length_needed']['0.05'], s
"
check "run files kept" test -n "$(ls q/runs/long_half_step_verlet_explicit_dt*.h5 2>/dev/null)"

finish precision_cli_test
