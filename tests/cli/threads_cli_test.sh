#!/usr/bin/env bash
# integrator.threads end to end (issue 5): `dilatancy-sim run` on 2 threads writes the same bits
# as on 1 thread (every dataset, /observables/delta first), a run stopped on 2 threads resumes
# on 1 thread bitwise identical to an uninterrupted run, the preparation is shared between
# thread counts, and bad counts are refused with exit 2 and one line naming the key.
# usage: threads_cli_test.sh PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
work=$2
src=$(cd "$(dirname "$0")/../.." && pwd)
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

# --- bad input --------------------------------------------------------------------------
expect_error "zero threads" "--set integrator.threads = 0: expected an integer in [1, 64]" \
  run --set integrator.threads=0 --out x.h5
expect_error "too many threads" "--set integrator.threads = 65: expected an integer in [1, 64]" \
  run --set integrator.threads=65 --out x.h5
expect_error "bench --threads 0" "--threads 0: expected an integer in [1, 64]" bench --threads 0
expect_error "bench --threads not a number" "--threads 1,x: expected integers" bench --threads 1,x
expect_error "bench --grain-steps not a number" "--grain-steps x: expected an integer >= 0" bench --grain-steps x
expect_error "bench unknown case" "n1000000_tiled" bench --case n2_tiled

# --- 1 and 2 threads, bit for bit -------------------------------------------------------------
# The regression scene (N = 300, prepared, sheared at U = 14 for 2 time units, ~20000 steps).
scene="$src/tests/regression/scenes/small_shear.toml"
"$tool" run "$scene" --out one.h5 --json --quiet >one.json
"$tool" run "$scene" --out two.h5 --json --quiet --set integrator.threads=2 >two.json
check "2 threads: the preparation of 1 thread is reused" $py -c "
import json; a = json.load(open('one.json')); b = json.load(open('two.json'))
assert b['prepared_reused'] and a['prepared_file'] == b['prepared_file'], (a, b)
assert a['steps'] == b['steps'] == 20000, (a['steps'], b['steps'])
"
cat >compare.py <<'PY'
import sys, h5py
a, b = h5py.File(sys.argv[1]), h5py.File(sys.argv[2])
delta_a, delta_b = a['observables/delta/value'][()], b['observables/delta/value'][()]
assert len(delta_a) > 100 and delta_a.tobytes() == delta_b.tobytes(), 'delta differs'
bad, names = [], []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset):
        names.append(name)
        if name not in b or obj[()].tobytes() != b[name][()].tobytes():
            bad.append(name)
a.visititems(visit)
assert not bad and len(names) > 20, bad
PY
check "1 and 2 threads: /observables/delta and every dataset bitwise identical" $py compare.py one.h5 two.h5

# --- stopped on 2 threads, resumed on 1 ----------------------------------------------------
long_args=(run "$scene" --quiet --set run.duration=8 --set run.checkpoint_interval=0.25)
"$tool" "${long_args[@]}" --out ref.h5 >/dev/null
"$tool" "${long_args[@]}" --set integrator.threads=2 --out cut.h5 >/dev/null 2>&1 &
pid=$!
sleep 0.8
kill -TERM "$pid" 2>/dev/null
wait "$pid"
rc=$?
check "SIGTERM on 2 threads: exit 130 with a checkpoint (or finished: exit 0)" test "$rc" -eq 130 -o "$rc" -eq 0
"$tool" "${long_args[@]}" --out cut.h5 --resume >/dev/null
check "resumed on 1 thread: complete" test -s cut.h5 -a ! -e cut.h5.partial -a ! -e cut.h5.checkpoint
check "stopped on 2 threads, resumed on 1: bitwise identical" $py compare.py ref.h5 cut.h5

finish "threads CLI"
