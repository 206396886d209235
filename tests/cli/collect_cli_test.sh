#!/usr/bin/env bash
# End-to-end checks of `dilatancy-fit collect` on a small sweep-like directory made with
# dilatancy-sim run (N = 80, Lx = 4, duration 10: about a second a run): DIR/runs/*.h5, the
# prepared packing in DIR/prepared/, a manifest, a killed run (NAME.partial) and a run file
# without complete = 1. Checks: three rows with every documented column (unit, description);
# the CSV equals the HDF5 bit for bit; --json parses and lists the skipped files with their
# reasons; U_c is estimated; a second collect reduces nothing and leaves the run files as they
# were; --plot writes two PNGs; bad input is refused with exit 2 and one line.
# usage: collect_cli_test.sh PATH/TO/dilatancy-fit PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
sim=$2
work=$3
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work/sweep/runs" && cd "$work" || exit 1

for U in 2 6 14; do
  "$sim" run --out sweep/runs/u$U.h5 --set grains.N=80 --set box.Lx=4 --set run.duration=10 \
    --set shear.U=$U --set contact.gamma=10 --set prepare.cache_dir=sweep/prepared --quiet \
    >sim$U.log 2>&1 ||
    { echo "FAIL (dilatancy-sim could not make the test run U = $U): $(cat sim$U.log)"; exit 1; }
done
check "the prepared packing is in sweep/prepared" test -n "$(ls sweep/prepared/*.h5 2>/dev/null)"
# A killed run (NAME.partial, complete = 0) and a run file that never got complete = 1.
cp sweep/runs/u14.h5 sweep/runs/u30.h5.partial
cp sweep/runs/u14.h5 sweep/runs/unfinished.h5
$py -c "
import h5py
for name in ('sweep/runs/u30.h5.partial', 'sweep/runs/unfinished.h5'):
    with h5py.File(name, 'r+') as f:
        f.attrs['complete'] = 0"
printf '[[point]]\nU = 2\nstate = "done"\n' >sweep/manifest.toml
sums_before=$(md5sum sweep/runs/u2.h5 sweep/runs/u6.h5 sweep/runs/u14.h5 | awk '{print $1}')

# --- bad input --------------------------------------------------------------------------
mkdir -p empty
expect_error "no directory" "collect takes one sweep directory; got 0" collect
expect_error "missing directory" "nope: not a folder" collect nope
expect_error "empty directory" "empty: no complete run files to collect" collect empty
expect_error "bad axis" "--uc-axis = lnU: expected \"U\" or \"logU\"" collect sweep --uc-axis lnU
expect_error "bad threshold" "--uc-threshold = -1: expected a finite number > 0" collect sweep --uc-threshold -1
expect_error "misspelt flag" "did you mean --suggest-refinement?" collect sweep --suggest-refinment
check "bad input reduced nothing" test "$sums_before" = "$(md5sum sweep/runs/u2.h5 sweep/runs/u6.h5 sweep/runs/u14.h5 | awk '{print $1}')"

# --- the first collect: three runs reduced ----------------------------------------------
"$tool" collect sweep --json --suggest-refinement >first.json 2>first.err
check "collect exit 0" test $? -eq 0
check "JSON: three rows reduced now, the skipped files with reasons" $py -c "
import json
d = json.load(open('first.json'))
assert d['rows'] == 3 and d['reduced'] == 3 and d['stored'] == 0, (d['rows'], d['reduced'], d['stored'])
assert [p['file'] for p in d['points']] == ['runs/u2.h5', 'runs/u6.h5', 'runs/u14.h5'], d['points']
assert [p['U'] for p in d['points']] == [2, 6, 14]
skipped = {s['file']: s['reason'] for s in d['skipped']}
assert set(skipped) == {'runs/u30.h5.partial', 'runs/unfinished.h5'}, skipped
assert 'incomplete' in skipped['runs/u30.h5.partial'], skipped
assert 'incomplete run file' in skipped['runs/unfinished.h5'], skipped
assert not any('prepared' in p['file'] for p in d['points'])
for p in d['points']:
    assert p['law'] == 'hooke' and p['gamma'] == 10 and p['N'] == 80 and p['Lx'] == 4, p
    assert p['mean_delta_error'] > 0 and p['F'] == p['f_mean'] / p['gamma'] and p['x'] == 0.1
    assert p['rest_height'] > 0 and p['P'] == 10 and p['P0'] == 0.1
assert len(d['uc']) == 1, d['uc']
u = d['uc'][0]
assert u['law'] == 'hooke' and u['gamma'] == 10 and u['threshold'] == 1 and u['points'] == 3, u
assert u['estimated'] is True and u['U_c'] > 0 and u['U_c_error'] > 0, u
if u['bracketed']:
    assert u['U_below'] < u['U_c'] < u['U_above'], u
    assert u['delta_below'] < 1 <= u['delta_above'], u
assert len(u['refinement']) >= 2 and sorted(u['refinement']) == u['refinement'], u['refinement']
print('U_c =', u['U_c'], '+-', u['U_c_error'], 'bracketed' if u['bracketed'] else 'extrapolated')
"
check "the runs now hold /reduction" $py -c "
import h5py
for U in (2, 6, 14):
    with h5py.File(f'sweep/runs/u{U}.h5', 'r') as f:
        assert f['reduction'].attrs['schema'] == b'dilatancy.reduction/1'
        assert b'collect' in f['reduction'].attrs['command_line']"
check "the skipped files were not touched" $py -c "
import h5py
for name in ('sweep/runs/u30.h5.partial', 'sweep/runs/unfinished.h5'):
    with h5py.File(name, 'r') as f:
        assert 'reduction' not in f, name"

# --- the table: HDF5 and CSV ------------------------------------------------------------
check "HDF5 table: schema, provenance, every column with unit and description" $py -c "
import h5py
f = h5py.File('sweep/collected.h5', 'r')
assert f.attrs['schema'] == b'dilatancy.collected/1'
for k in ('tool_version', 'created_by', 'sweep_dir', 'git_hash', 'command_line'):
    assert k in f.attrs, k
assert f.attrs['sweep_dir'].decode().endswith('/sweep')
cols = ('U gamma law seed mean_delta mean_delta_error n_effective f_mean f_mean_error F x phi '
        'rest_height sigma g P file P0 N Lx f_peak f_max layer_thickness transient_end '
        'steady_duration warning_count reduction_options').split()
p = f['points']
assert sorted(p) == sorted(cols), sorted(set(p) ^ set(cols))
for c in cols:
    assert p[c].shape == (3,), (c, p[c].shape)
    assert 'unit' in p[c].attrs and 'description' in p[c].attrs, c
assert [s.decode() for s in p['law'][()]] == ['hooke'] * 3
uc = f['uc']
for c in ('gamma', 'law', 'U_c', 'U_c_error', 'method', 'bracketed', 'estimated', 'threshold'):
    assert uc[c].shape == (1,), c"
check "CSV equals the HDF5 bit for bit" $py -c "
import csv, math, struct, h5py
rows = list(csv.reader(open('sweep/collected.csv', newline='')))
header, body = rows[0], rows[1:]
p = h5py.File('sweep/collected.h5', 'r')['points']
assert len(body) == 3 and set(header) == set(p), header
bits = lambda v: struct.pack('<d', v)
for j, name in enumerate(header):
    column = p[name][()]
    for i, text in enumerate(r[j] for r in body):
        v = column[i]
        if isinstance(v, bytes):
            assert text == v.decode(), (name, text, v)
        elif p[name].dtype.kind == 'i':
            assert int(text) == int(v), (name, text, v)
        else:
            assert (math.isnan(v) and text == 'nan') or bits(float(text)) == bits(float(v)), (name, text, v)"
check "the JSON rows are the table's rows" $py -c "
import json, math, h5py
d = json.load(open('first.json'))
p = h5py.File('sweep/collected.h5', 'r')['points']
for i, row in enumerate(d['points']):
    for k, v in row.items():
        h = p[k][i]
        h = h.decode() if isinstance(h, bytes) else h
        assert (v is None and math.isnan(h)) or v == h, (k, v, h)"

# --- a second collect: nothing recomputed -----------------------------------------------
sums_reduced=$(md5sum sweep/runs/u2.h5 sweep/runs/u6.h5 sweep/runs/u14.h5 | awk '{print $1}')
"$tool" collect sweep >second.txt 2>second.err
check "second collect exit 0" test $? -eq 0
check "second collect reduces nothing" grep -q "3 runs (reduced: 0, stored: 3), skipped: 2" second.txt
check "second collect leaves the run files as they were" test "$sums_reduced" = "$(md5sum sweep/runs/u2.h5 sweep/runs/u6.h5 sweep/runs/u14.h5 | awk '{print $1}')"
check "text output lists the skipped files" grep -q "runs/u30.h5.partial: incomplete" second.txt
check "text output has U_c" grep -q "U_c = " second.txt
"$tool" reduce sweep/runs/u6.h5 --json >reduce.json 2>reduce.err
check "reduce sees the /reduction collect wrote (same default options)" $py -c "
import json
r, c = json.load(open('reduce.json')), json.load(open('first.json'))
assert r['stored'] is True
assert r['mean_delta'] == c['points'][1]['mean_delta'] and r['F'] == c['points'][1]['F']"

# --- other outputs, other axes, pictures -------------------------------------------------
"$tool" collect sweep --out elsewhere.h5 --csv elsewhere.csv --uc-axis logU --json >log.json 2>log.err
check "--out/--csv and --uc-axis logU" $py -c "
import json, os
d = json.load(open('log.json'))
assert os.path.exists('elsewhere.h5') and os.path.exists('elsewhere.csv')
assert 'ln U' in d['uc'][0]['method'], d['uc'][0]['method']"
"$tool" collect sweep --plot >plot.txt 2>plot.err
check "--plot exit 0" test $? -eq 0
check "two complete PNGs" $py -c "
for n in ('sweep/delta_vs_U.png', 'sweep/delta_vs_gamma.png'):
    assert open(n, 'rb').read(8) == b'\x89PNG\r\n\x1a\n', n"
check "no partial files left" test -z "$(ls sweep/*.partial 2>/dev/null)"
"$tool" collect sweep --json >third.json 2>third.err
check "pictures and tables in DIR are not rows" $py -c "
import json
d = json.load(open('third.json'))
assert d['rows'] == 3 and d['reduced'] == 0 and d['ignored'] >= 5, (d['rows'], d['ignored'])"

finish "collect_cli_test"
