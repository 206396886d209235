#!/usr/bin/env bash
# End-to-end checks of dilatancy-sim as a user meets it: bad scenes are refused with exit 2 and
# one line naming the key, the value and what is allowed; the example scenes give their
# analytic answers; the same seed gives bitwise the same file; a run killed (SIGKILL, SIGTERM)
# and resumed ends bitwise identical to an uninterrupted one; prepared states are reused.
# usage: sim_cli_test.sh PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
work=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

# --- bad input --------------------------------------------------------------------------
printf '[contact]\ngamm = 3\n' >misspelt.toml
expect_error "misspelt key" "unknown key contact.gamm; did you mean contact.gamma?" run misspelt.toml --out x.h5
printf '[contct]\ngamma = 3\n' >misspelt_table.toml
expect_error "misspelt table" "did you mean [contact]?" run misspelt_table.toml --out x.h5
expect_error "negative gamma" "--set contact.gamma = -1: expected a finite number >= 0" run --set contact.gamma=-1 --out x.h5
expect_error "NaN dt" "--set integrator.dt = nan: expected a finite number > 0" run --set integrator.dt=nan --out x.h5
expect_error "unknown --set table" "unknown table [shera]; did you mean [shear]?" run --set shera.U=3 --out x.h5
expect_error "unknown --set key" "unknown key shear.V; did you mean shear.U?" run --set shear.V=3 --out x.h5
expect_error "--set without =" "expected table.key=value" run --set shear.U --out x.h5
expect_error "law typo" "contact.law = \"hook\": expected one of \"hooke\", \"hertz\" (did you mean \"hooke\"?)" run --set contact.law=hook --out x.h5
expect_error "two damping forms" "give at most one of the three" run --set contact.gamma=3 --set contact.restitution=0.5 --out x.h5
expect_error "restitution out of range" "--set contact.restitution = 1.5: expected a number in [0, 1]" run --set contact.restitution=1.5 --out x.h5
expect_error "Hertz with restitution" "depend on the impact speed" run --set contact.law=hertz --set contact.restitution=0.5 --out x.h5
printf '[grains]\nx = [1.0, 2.0]\ny = [1.0]\n[prepare]\nenabled = false\n[walls]\ntop = false\n' >lengths.toml
expect_error "list lengths" "grains.y has 1 entries, grains.x 2: expected the same number" run lengths.toml --out x.h5
printf '[grains]\nx = [1.0]\ny = [1.0]\n' >explicit_prepare.toml
expect_error "explicit grains with preparation" "set prepare.enabled = false" run explicit_prepare.toml --out x.h5
expect_error "missing --out" "--out RUN.h5 is required" run
expect_error "missing scene" "no such configuration file" run nope.toml --out x.h5
printf 'this is = = not toml\n' >broken.toml
expect_error "broken TOML" "not valid TOML" run broken.toml --out x.h5
expect_error "unknown command" "did you mean run?" rn
check "no output left by refused runs" test ! -e x.h5 -a ! -e x.h5.partial

# --- example scenes with analytic answers -------------------------------------------------
"$tool" run "$src/examples/01_two_disk_collision/scene.toml" --out two.h5 --quiet >/dev/null
check "two-disk run" test -s two.h5
# e = 0.97548 (SPEC §7); the explicit dashpot's first-order error at dt = 1e-4 is ~1.1e-3.
check "two-disk restitution" $py -c "
import h5py, math
v = h5py.File('two.h5')['particles/grains/velocity/value'][-1]
zeta = 10 / (4 * math.sqrt(2e5 * 0.5)); e = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
assert abs(-v[0][0] - e) < 1.5e-3 and abs(v[1][0] - e) < 1.5e-3, (v, e)
assert abs(v[0][0] + v[1][0]) < 1e-12  # momentum
"
"$tool" run "$src/examples/02_grain_on_floor/scene.toml" --out floor.h5 --quiet >/dev/null
check "grain comes to rest on the floor" $py -c "
import h5py
f = h5py.File('floor.h5')
assert f['observables/kinetic_energy/value'][-1] < 1e-12
y = f['particles/grains/position/value'][-1][0][1]
assert 1.0 < y < 2.5, y
assert 'delta' not in f['observables']  # no piston, no dilation series
"

# --- provenance: the binary names the tree it was built from -----------------------------
# The hash is taken at every build (engine/write_build_info.cmake): an edit or a commit after the
# last configure shows in it. (Run the tests on the tree the binary was built from.)
if tree=$(git -C "$src" describe --always --dirty --abbrev=12 2>/dev/null); then
  check "--version names the tree ($tree)" bash -c '[[ "$("$1" --version)" == *"($2)"* ]]' _ "$tool" "$tree"
fi

# --- regression answers, determinism, prepared-state reuse ----------------------------------
check "regression answers" $py "$src/tests/regression/check.py" "$tool" "$work/regression"
scene="$src/tests/regression/scenes/small_shear.toml"
"$tool" run "$scene" --out a.h5 --json --quiet >a.json
"$tool" run "$scene" --out b.h5 --json --quiet >b.json
check "prepared state reused" $py -c "
import json; a = json.load(open('a.json')); b = json.load(open('b.json'))
assert b['prepared_reused'] and a['prepared_file'] == b['prepared_file'], (a, b)
"
cat >compare.py <<'PY'
import sys, h5py
a, b = h5py.File(sys.argv[1]), h5py.File(sys.argv[2])
bad = []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset):
        if name not in b or obj[()].tobytes() != b[name][()].tobytes():
            bad.append(name)
a.visititems(visit)
n = []
a.visititems(lambda name, o: n.append(name) if isinstance(o, h5py.Dataset) else None)
assert not bad and len(n) > 20, bad
PY
check "same seed, same build: bitwise identical datasets" $py compare.py a.h5 b.h5

# --- spatial order (integrator.sort_every): the file lists grains in the scene's order -------
# Renumbering at every list rebuild (K = 1) against never: the radii, species and the first
# snapshot are bitwise the same; later snapshots differ only by the changed order of the force
# sums. Measured at t = 0.1 (1000 steps): |dq| = 7e-15, |dv| = 8e-12 from a packing in random
# order; from one the preparation left in cell order |dq| = 0, |dv| = 9e-16. The bounds leave
# three or more orders of magnitude, and a grain written under another grain's id would be off
# by ~1.
sort_args=(run "$scene" --quiet --set run.duration=0.1 --set run.snapshot_dt=0.05)
"$tool" "${sort_args[@]}" --set integrator.sort_every=0 --out unsorted.h5 >/dev/null
"$tool" "${sort_args[@]}" --set integrator.sort_every=1 --out sorted.h5 >/dev/null
check "sorted run: file in original grain order" $py -c "
import h5py, numpy as np
a, b = h5py.File('unsorted.h5'), h5py.File('sorted.h5')
g = 'particles/grains/'
for k in ['radius', 'species', 'position/value', 'velocity/value']:
    assert a[g + k].shape == b[g + k].shape, k
for k in ['radius', 'species']:
    assert a[g + k][()].tobytes() == b[g + k][()].tobytes(), k
assert a[g + 'position/value'][0].tobytes() == b[g + 'position/value'][0].tobytes()
q, q0 = b[g + 'position/value'][-1], a[g + 'position/value'][-1]
v, v0 = b[g + 'velocity/value'][-1], a[g + 'velocity/value'][-1]
# The sums did change order, so the sort happened. The prepared state is already in cell order
# (the preparation sorts), so over 1000 steps the difference may be in the velocities alone.
assert q.tobytes() != q0.tobytes() or v.tobytes() != v0.tobytes()
d = q - q0
d[:, 0] -= 8.0 * np.round(d[:, 0] / 8.0)  # minimum image, Lx = 8
assert np.abs(d).max() < 1e-10, np.abs(d).max()
assert np.abs(v - v0).max() < 1e-7
"

# --- kill and resume ----------------------------------------------------------------------
# 40 time units (about 2 s in a release build); under the sanitizers (DILATANCY_SANITIZED, set by
# the sanitize test preset), which run ~10x slower, 8: the kills still land mid-run, and the
# script's eight long runs stop being most of the ASan pass.
long_duration=40
[ -n "${DILATANCY_SANITIZED:-}" ] && long_duration=8
long_args=(run "$scene" --quiet --set run.duration=$long_duration --set run.checkpoint_interval=0.5)
started=$(date +%s.%N)
"$tool" "${long_args[@]}" --out ref.h5 >/dev/null
ref_seconds=$($py -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$started" "$(date +%s.%N)")
# The kills land at fractions of the reference run's wall time (fixed delays of 0.4, 0.9 and 1.3 s
# let the third, resumed run finish on a host where the run takes 1.3 s): together about half
# a run, so the last one is cut too.
at() { $py -c "import sys; print('%.3f' % (float(sys.argv[1]) * float(sys.argv[2])))" "$ref_seconds" "$1"; }
kills=0
for delay in "$(at 0.12)" "$(at 0.18)" "$(at 0.24)"; do
  resume=()
  [ -e cut.h5.checkpoint ] && resume=(--resume)
  "$tool" "${long_args[@]}" --out cut.h5 "${resume[@]}" >/dev/null 2>&1 &
  pid=$!
  sleep "$delay"
  kill -KILL "$pid" 2>/dev/null && kills=$((kills + 1))
  wait "$pid" 2>/dev/null
done
check "some kills landed mid-run" test "$kills" -ge 1
check "killed run has no complete-looking file" test ! -e cut.h5 -o -e cut.h5.partial -o "$kills" -eq 0
"$tool" "${long_args[@]}" --out cut.h5 --resume >/dev/null
check "resumed run complete" test -s cut.h5 -a ! -e cut.h5.partial -a ! -e cut.h5.checkpoint
check "SIGKILL x$kills + resume: bitwise identical" $py compare.py ref.h5 cut.h5

"$tool" "${long_args[@]}" --out term.h5 >/dev/null 2>&1 &
pid=$!
sleep "$(at 0.4)"
kill -TERM "$pid"
wait "$pid"
rc=$?
check "SIGTERM: exit 130 with a checkpoint" test "$rc" -eq 130 -a -e term.h5.checkpoint -a -e term.h5.partial -a ! -e term.h5
"$tool" "${long_args[@]}" --out term.h5 --resume >/dev/null
check "SIGTERM + resume: bitwise identical" $py compare.py ref.h5 term.h5
"$tool" "${long_args[@]}" --out other.h5 >/dev/null 2>&1 &
pid=$!
wait_for 120 test -e other.h5.checkpoint
kill -KILL "$pid"
wait "$pid" 2>/dev/null
check "a resumed file is refused for another scene" bash -c "
  '$tool' ${long_args[*]} --set shear.U=5 --out other.h5 --resume 2>&1 | grep -q 'written for another scene'"

# The SUNDIALS piston: runs, and a run killed and resumed stays bitwise identical (its state
# is (t, Y, Ydot) alone, restarted every step).
cv_args=(run "$scene" --quiet --set piston.integrator=sundials --set run.duration=6 --set run.checkpoint_interval=0.25)
"$tool" "${cv_args[@]}" --out cv_ref.h5 >/dev/null
check "SUNDIALS piston run complete" test -s cv_ref.h5
"$tool" "${cv_args[@]}" --out cv_cut.h5 >/dev/null 2>&1 &
pid=$!
sleep 0.6
kill -KILL "$pid" 2>/dev/null
wait "$pid" 2>/dev/null
"$tool" "${cv_args[@]}" --out cv_cut.h5 --resume >/dev/null
check "SUNDIALS piston: SIGKILL + resume bitwise identical" $py compare.py cv_ref.h5 cv_cut.h5

before=$(stat -c %Y.%s ref.h5)
check "--resume of a complete run does nothing" bash -c "'$tool' ${long_args[*]} --out ref.h5 --resume | grep -q 'nothing to resume'"
check "... and leaves the file as it was" test "$(stat -c %Y.%s ref.h5)" = "$before"

# SIGTERM during the preparation: exit 130 with a message, nothing that looks complete.
# The signal goes once the preparation's progress shows (a fixed 0.5 s was within 0.1 s of the
# whole preparation on this session's host).
"$tool" run "$scene" --progress --set run.seed=77 --out prep_term.h5 >/dev/null 2>prep_term.err &
pid=$!
wait_for 60 grep -q "prepare:" prep_term.err
kill -TERM "$pid"
wait "$pid"
rc=$?
check "SIGTERM in the preparation: exit 130" test "$rc" -eq 130
check "... says so" grep -q "interrupted during the preparation" prep_term.err
check "... leaves no run file" test ! -e prep_term.h5

finish "sim CLI"
