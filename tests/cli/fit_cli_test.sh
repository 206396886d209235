#!/usr/bin/env bash
# End-to-end checks of `dilatancy-fit reduce` on a real small run (N = 300, Lx = 8, duration 20:
# a few seconds of dilatancy-sim): an incomplete file is refused with exit 2 and left alone;
# the reduction writes /reduction (datasets with unit and description); --json prints one
# parseable object with the documented keys; a second reduce with the same options prints the
# stored results without touching the file; other options need --force, which replaces
# /reduction; --plot writes a complete PNG; bad flags are refused with exit 2 and one line.
# usage: fit_cli_test.sh PATH/TO/dilatancy-fit PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
sim=$2
work=$3
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

"$sim" run --out run.h5 --set grains.N=300 --set box.Lx=8 --set run.duration=20 --quiet \
  >sim.log 2>&1 || { echo "FAIL (dilatancy-sim could not make the test run): $(cat sim.log)"; exit 1; }
cp run.h5 pristine.h5

# --- an incomplete run ------------------------------------------------------------------
cp pristine.h5 incomplete.h5
$py -c "import h5py; f = h5py.File('incomplete.h5', 'r+'); f.attrs['complete'] = 0; f.close()"
sum_before=$(md5sum incomplete.h5)
expect_error "incomplete run refused" "incomplete run file" reduce incomplete.h5
check "refused file untouched" test "$sum_before" = "$(md5sum incomplete.h5)"
"$tool" reduce incomplete.h5 --allow-incomplete --json >inc.json 2>inc.err
check "--allow-incomplete reduces (exit 0)" test $? -eq 0
check "--allow-incomplete writes nothing" test "$sum_before" = "$(md5sum incomplete.h5)"
check "--allow-incomplete says so" $py -c "
import json; d = json.load(open('inc.json'))
assert d['written'] is False and any('incomplete run' in w for w in d['warnings']), d"
expect_error "--plot needs a complete run" "--plot with --allow-incomplete" reduce incomplete.h5 --allow-incomplete --plot

# --- bad input --------------------------------------------------------------------------
expect_error "no file" "reduce takes one run file; got 0" reduce
expect_error "missing file" "nope.h5: no such file" reduce nope.h5
expect_error "misspelt flag" "did you mean --rel-error?" reduce run.h5 --rel-eror 0.1
expect_error "negative rel error" "--rel-error = -1: expected a finite number > 0" reduce run.h5 --rel-error -1
expect_error "threshold out of range" "--layer-threshold = 1.5: expected a number in (0, 1)" reduce run.h5 --layer-threshold 1.5
expect_error "transient past the end" "--transient = 30: expected a time at least 16 samples before the end" reduce run.h5 --transient 30
expect_error "f_max above Nyquist" "--f-max = 60: expected a number in" reduce run.h5 --f-max 60
expect_error "unknown command" "did you mean reduce?" redcue run.h5
check "bad input left the run untouched" cmp -s run.h5 pristine.h5

# --- the reduction ----------------------------------------------------------------------
"$tool" reduce run.h5 --json >first.json 2>first.err
check "reduce exit 0" test $? -eq 0
check "JSON has the documented keys" $py -c "
import json, math
d = json.load(open('first.json'))
keys = ('mean_delta mean_delta_error n_effective transient_end tau_int warnings f_peak f_mean f_max '
        'f_mean_at_half_fmax f_mean_at_quarter_fmax F x gamma dilated_layer_thickness dilated_layer_phi file').split()
missing = [k for k in keys if k not in d]
assert not missing, missing
assert d['written'] is True and d['stored'] is False and d['replaced'] is False
assert d['gamma'] == 10 and abs(d['x'] - 0.1) < 1e-15 and d['f_max'] == 50
assert abs(d['F'] - d['f_mean'] / d['gamma']) < 1e-15
assert d['mean_delta_error'] > 0 and 0 < d['transient_end'] < 20 and d['dilated_layer_thickness'] > 0
assert 0 < d['dilated_layer_phi'] < 1 and isinstance(d['warnings'], list)"
check "/reduction written with units" $py -c "
import h5py
f = h5py.File('run.h5', 'r')
assert f.attrs['complete'] == 1
r = f['reduction']
assert r.attrs['schema'] == b'dilatancy.reduction/1', r.attrs['schema']
for k in ('mean_delta', 'f_mean', 'F', 'x', 'dilated_layer_phi', 'options', 'tool_version', 'git_hash'):
    assert k in r.attrs, k
for d in ('spectrum/frequency', 'spectrum/density', 'blocking/error', 'mser/statistic'):
    assert 'unit' in r[d].attrs and 'description' in r[d].attrs, d
assert r['spectrum/frequency'].shape == r['spectrum/density'].shape
assert 'observables/delta' in f and 'particles/grains/position' in f  # the run itself is intact"
check "no temporary file left" test ! -e run.h5.reducing

# --- a second reduce: stored results, nothing recomputed or rewritten -------------------
sum_reduced=$(md5sum run.h5)
"$tool" reduce run.h5 --json >second.json 2>second.err
check "second reduce exit 0" test $? -eq 0
check "second reduce leaves the file as it was" test "$sum_reduced" = "$(md5sum run.h5)"
check "second reduce prints the stored numbers" $py -c "
import json
a, b = json.load(open('first.json')), json.load(open('second.json'))
assert b['stored'] is True and b['written'] is False
for k in ('mean_delta', 'mean_delta_error', 'f_mean', 'F', 'dilated_layer_phi', 'warnings'):
    assert a[k] == b[k], (k, a[k], b[k])"
"$tool" reduce run.h5 >text.txt 2>&1
check "text output" grep -q "already reduced with these options" text.txt
check "text output has <delta>" grep -q "<delta>" text.txt
expect_error "other options need --force" "pass --force to replace it" reduce run.h5 --layer-threshold 0.2
check "refusal left the file as it was" test "$sum_reduced" = "$(md5sum run.h5)"
"$tool" reduce run.h5 --layer-threshold 0.2 --force --json >forced.json 2>forced.err
check "--force replaces /reduction" $py -c "
import json, h5py
d = json.load(open('forced.json'))
assert d['replaced'] is True and d['written'] is True
assert h5py.File('run.h5', 'r')['reduction'].attrs['layer_threshold'] == 0.2"
check "--force with a higher threshold gives a thinner layer" $py -c "
import json
a, b = json.load(open('first.json')), json.load(open('forced.json'))
assert b['dilated_layer_thickness'] < a['dilated_layer_thickness'], (a['dilated_layer_thickness'], b['dilated_layer_thickness'])"
"$tool" reduce run.h5 --transient 10 --force --json >given.json 2>given.err
check "--transient T is used" $py -c "
import json; d = json.load(open('given.json'))
assert d['transient_method'] == 'given' and abs(d['transient_end'] - 10) < 1e-9, d['transient_end']"

# --- a picture --------------------------------------------------------------------------
"$tool" reduce run.h5 --transient 10 --plot >plot.txt 2>plot.err
check "--plot exit 0" test $? -eq 0
check "--plot reuses the stored reduction" grep -q "already reduced" plot.txt
check "PNG written" $py -c "assert open('run.reduction.png', 'rb').read(8) == b'\x89PNG\r\n\x1a\n'"
check "no partial PNG left" test ! -e run.reduction.png.partial

finish "fit_cli_test"
