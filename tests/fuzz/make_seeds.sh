#!/usr/bin/env bash
# Regenerates the HDF5 seed files of tests/fuzz/seeds/ from real (tiny) runs of the tools:
# a run file (complete, with /reduction, and a killed one's .partial), its prepared state and
# checkpoint, a collected table (synthetic and collected from the run) and a fit file.
# The TOML seeds are copies of the examples and hand-written files, not made here.
#   usage: tests/fuzz/make_seeds.sh BUILD_DIR      (a release build with dilatancy-sim,
#                                                    dilatancy-fit and make_synthetic_table)
set -euo pipefail
build=$(cd "$1" && pwd)
seeds=$(cd "$(dirname "$0")" && pwd)/seeds
sim=$build/engine/dilatancy-sim
fitter=$build/fitting/dilatancy-fit
make_table=$build/tests/make_synthetic_table
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

# The scene of prepared_state_fuzz.cpp (its key must match): N = 20 grains in Lx = 6.
cat >scene.toml <<'EOF'
[grains]
N = 20
[box]
Lx = 6.0
[prepare]
max_time = 50.0
[run]
duration = 3.0
sample_dt = 0.01
snapshot_dt = 1.0
checkpoint_interval = 1.0
EOF
mkdir -p sweep/runs
"$sim" run scene.toml --out sweep/runs/run.h5 --set prepare.cache_dir=prepared --quiet >/dev/null
"$fitter" reduce sweep/runs/run.h5 >/dev/null
cp sweep/runs/run.h5 run_reduced.h5

# A killed run: the same scene, longer, stopped by SIGTERM once its first checkpoint exists.
"$sim" run scene.toml --out long.h5 --set prepare.cache_dir=prepared --set run.duration=1000 \
  --quiet >/dev/null 2>&1 &
pid=$!
for _ in $(seq 200); do
  [ -e long.h5.checkpoint ] && break
  sleep 0.05
done
kill -TERM "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
[ -e long.h5.checkpoint ] || { echo "make_seeds: no checkpoint was written" >&2; exit 1; }

"$make_table" synthetic.h5
"$fitter" collect sweep >/dev/null
"$fitter" fit synthetic.h5 --out fit.h5 --bootstrap 10 --global-evaluations 100 --seed 1 >/dev/null


cp run_reduced.h5 "$seeds/run_file/run_reduced.h5"
cp long.h5.partial "$seeds/run_file/killed_partial.h5"  # not *.partial: .gitignore
cp long.h5.checkpoint "$seeds/checkpoint/killed.h5.checkpoint"
cp prepared/*.h5 "$seeds/prepared_state/"
cp synthetic.h5 "$seeds/collected_table/synthetic.h5"
cp sweep/collected.h5 "$seeds/collected_table/collected.h5"
cp fit.h5 "$seeds/fit_file/fit.h5"
# The same contents in HDF5's most compact layout (a third of the size: faster mutations).
for f in run_file/run_reduced.h5 run_file/killed_partial.h5 fit_file/fit.h5 \
         collected_table/collected.h5 checkpoint/killed.h5.checkpoint; do
  /usr/bin/python3 "$(dirname "$seeds")/compact_h5.py" "$seeds/$f" "$seeds/${f%%.*}_compact.${f#*.}"
done
ls -l "$seeds"/*/
