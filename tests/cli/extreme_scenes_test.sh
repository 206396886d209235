#!/usr/bin/env bash
# The extreme scenes of issue 4 (SPEC §6): each either runs to its end with the energy balance
# holding, or stops at once with a message naming the parameter and the limit it broke. Never a
# NaN in an output file: a run that diverges stops within one sampling interval and leaves its
# last checkpoint and a finite .partial file behind.
# usage: extreme_scenes_test.sh PATH/TO/dilatancy-sim WORKDIR [--slow]
#   --slow adds the expensive scenes (gamma' = 2e4 with its sub-stepped preparation, the light
#   piston on SUNDIALS, the deep Hertz packing).
set -u
tool=$1
work=$2
slow=${3:-}
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

# A small sheared packing: 100 grains in a box 8 wide, one time unit of shear.
base=(--set grains.N=100 --set box.Lx=8 --set run.duration=1 --set run.checkpoint_interval=0.1
      --set prepare.cache_dir="$work/prepared" --quiet --json)

# The energy balance holds when the residual E(T) − E(0) − (work in − dissipated) is within 5%
# of the larger of the work put in and the energy dissipated, plus 0.05 m g σ1 for runs that
# exchange almost no energy (U = 0). Measured (docs/numerics.md): 0.01–0.3% for every scene
# here but the damping-dominated one, whose residual is the half-step scheme's first-order
# damping error: 2.7% at the automatic 7 sub-steps, 1.5% at 14, 0.4% at 28.
balanced() {  # balanced FILE.json
  $py - "$1" <<'EOF'
import json, sys
j = json.load(open(sys.argv[1]))
scale = max(abs(j["work_in"]), j["dissipated"])
ok = j["complete"] and abs(j["energy_residual"]) <= 0.05 * scale + 0.05
print(f'  residual {j["energy_residual"]:.4g} against {scale:.4g} ({j["substeps"]} sub-steps, piston {j["piston_integrator"]})')
sys.exit(0 if ok else 1)
EOF
}

runs_balanced() {  # runs_balanced NAME --set ...
  local name=$1
  shift
  local start=$SECONDS
  if "$tool" run --out "$name.h5" "${base[@]}" "$@" >"$name.json" 2>"$name.err"; then
    echo "$name: ran in $((SECONDS - start)) s"
    check "$name: energy balance" balanced "$name.json"
    check "$name: no checkpoint left" test ! -e "$name.h5.checkpoint"
  else
    fail "$name: exit $?: $(cat "$name.err")"
  fi
}

# stops_with NAME EXIT FRAGMENT --set ...: exit code and a one-line message naming the parameter.
stops_with() {
  local name=$1 code=$2 fragment=$3
  shift 3
  "$tool" run --out "$name.h5" "${base[@]}" "$@" >"$name.json" 2>"$name.err"
  local rc=$?
  if [ "$rc" -eq "$code" ] && grep -qF -- "$fragment" "$name.err" && [ "$(wc -l <"$name.err")" -eq 1 ]; then
    pass
  else
    fail "$name: exit $rc (wanted $code), message: $(cat "$name.err") (wanted '$fragment')"
  fi
}

# No NaN or inf anywhere in a file's float datasets.
all_finite() {
  $py - "$1" <<'EOF'
import sys, h5py, numpy as np
bad = []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f" and not np.all(np.isfinite(obj[()])):
        bad.append(name)
with h5py.File(sys.argv[1], "r") as f:
    f.visititems(visit)
print("  non-finite datasets:", bad if bad else "none")
sys.exit(1 if bad else 0)
EOF
}

# --- scenes that must run, with the energy balance ---------------------------------------
runs_balanced elastic --set contact.gamma=0
runs_balanced heavy_piston --set piston.M=1e4
runs_balanced no_shear --set shear.U=0
runs_balanced no_pressure --set piston.P=0
runs_balanced high_pressure --set piston.P=1e4
check "high pressure: the check warned about the overlaps" \
  $py -c 'import json,sys; sys.exit(0 if json.load(open("high_pressure.json"))["stability_warnings"] > 0 else 1)'
runs_balanced one_grain --set grains.N=1
"$tool" run --out empty.h5 --set grains.N=0 --set prepare.enabled=false --set walls.top=false \
  --set run.duration=0.1 --quiet --json >empty.json 2>empty.err
check "N = 0 without a piston: an empty run completes" test -e empty.h5

# --- scenes that must stop at once, naming the parameter and the limit --------------------
stops_with fast_shear 2 "shear.U: grain_grain_small_small: expected overlap" --set shear.U=500
stops_with fast_shear_limit 2 "beyond integrator.max_overlap = 0.2" --set shear.U=500
stops_with no_grains 2 "grains.N = 0 with prepare.enabled = true" --set grains.N=0
stops_with no_grains_free_piston 2 "grains.N = 0 with a free piston" --set grains.N=0 \
  --set prepare.enabled=false --set piston.Y0=10
stops_with stiff_damping_no_substeps 2 "integrator.dt: grain_grain_small_small: dt/dt_crit" \
  --set contact.gamma=2e4 --set integrator.substeps=1
stops_with light_piston_explicit 2 "piston.M: piston: omega_p*dt" --set piston.M=0.001 \
  --set piston.integrator=explicit --set integrator.substeps=1
printf '[grains]\nx = [1.0, 1.5]\ny = [3.0, 3.0]\n[prepare]\nenabled = false\n[walls]\ntop = false\n' >overlap.toml
"$tool" run overlap.toml --out overlap.h5 --quiet >/dev/null 2>overlap.err
rc=$?
check "overlapping start: exit 2 naming grains.x, grains.y" \
  test "$rc" -eq 2 -a "$(grep -c 'the starting state overlaps: grain 0 overlaps by 0.5 .*grains.x, grains.y' overlap.err)" -eq 1
check "overlapping start: no file written" test ! -e overlap.h5 -a ! -e overlap.h5.partial

# --- a run forced past its stability limit: stopped within a sampling interval -----------
# Grains dropped onto the floor (no preparation, no piston) at Δt = 3e-3, 1.8 × the limit.
"$tool" run --out diverge.h5 --set grains.N=100 --set box.Lx=8 --set run.duration=10 \
  --set run.checkpoint_interval=0.1 --set prepare.enabled=false --set walls.top=false \
  --set integrator.dt=3e-3 --set run.sample_dt=3e-3 --set integrator.substeps=1 --force --quiet \
  >diverge.json 2>diverge.err
rc=$?
echo "  diverging run: $(cat diverge.err)"
check "diverging run: exit 3 (numerical)" test "$rc" -eq 3
check "diverging run: the message names the step and the limit" \
  grep -qE "(overlap .* at grain [0-9]+, step [0-9]+|non-finite .* at step [0-9]+)" diverge.err
check "diverging run: its last checkpoint is intact" test -s diverge.h5.checkpoint
check "diverging run: the partial file holds only finite numbers" all_finite diverge.h5.partial
check "diverging run: no complete file" test ! -e diverge.h5

if [ "$slow" = "--slow" ]; then
  runs_balanced stiff_damping --set contact.gamma=2e4          # auto sub-steps (measured: 7)
  runs_balanced light_piston --set piston.M=0.001 --set piston.integrator=sundials
  runs_balanced deep_hertz --set contact.law=hertz --set piston.P=1000  # static overlaps ~10%
fi

finish extreme_scenes
