#!/usr/bin/env bash
# End-to-end checks of `dilatancy-fit fit` on a synthetic collected table (make_synthetic_table:
# the paper's F(x), C1 = 5e-3, C2 = 6e-3, 3% noise on F, 5% on <delta>), and of
# `dilatancy-model phase --fit` reading the result: bad input is refused with exit 2 and one
# line; --json prints one parseable object with the documented keys; the fit recovers the
# known constants within its 95% intervals; FIT.h5 and FIT.md are complete and NaN-free; the
# same seed gives the same numbers; --plot writes four PNGs; the reduced model takes C1, C2,
# phi and F(x) from the fit and draws the table's runs on the phase diagram.
# usage: fitcmd_cli_test.sh PATH/TO/dilatancy-fit PATH/TO/dilatancy-model PATH/TO/make_synthetic_table WORKDIR
set -u
tool=$1
model=$2
make_table=$3
work=$4
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

"$make_table" table.h5 || { echo "FAIL (make_synthetic_table)"; exit 1; }
"$make_table" mixed.h5 mixed || { echo "FAIL (make_synthetic_table mixed)"; exit 1; }
quick=(--bootstrap 40 --global-evaluations 500)

# --- bad input --------------------------------------------------------------------------
expect_error "no table" "fit takes one collected table; got 0" fit
expect_error "missing table" "nope.h5" fit nope.h5
expect_error "misspelt flag" "did you mean --bootstrap?" fit table.h5 --bootstrp 30
expect_error "too few draws" "--bootstrap = 5: expected an integer in [10, 1000000]" fit table.h5 --bootstrap 5
expect_error "unknown F model" "--F-model = 'cubic': expected best_aic, three_term_alpha_fixed" fit table.h5 --F-model cubic
expect_error "unknown model list" "--models = 'quartic': expected three_term_alpha_fixed" fit table.h5 --models pure_power,quartic
expect_error "F model not fitted" "not among --models" fit table.h5 --models pure_power --F-model three_term
expect_error "phi above 1" "--phi = 1.5: expected a number in (0, 1]" fit table.h5 --phi 1.5
expect_error "inverted exponent box" "expected 0 < exponent_min < exponent_max" fit table.h5 --exponent-min 2 --exponent-max 1
expect_error "unknown algorithm" "--global-algorithm = 'crs': expected mlsl_lds or direct_l" fit table.h5 --global-algorithm crs
expect_error "unknown bootstrap mode" "expected runs, conditions or two_stage" fit table.h5 --bootstrap-mode cases
expect_error "two laws, no --law" "choose one with --law" fit mixed.h5
check "bad input wrote nothing" test ! -e fit.h5 -a ! -e fit.md

# --- the fit ----------------------------------------------------------------------------
"$tool" fit table.h5 --out fit.h5 --json "${quick[@]}" --seed 3 >fit.json 2>fit.err
check "fit exit 0" test $? -eq 0
check "JSON has the documented keys and recovers the truth" $py -c "
import json
d = json.load(open('fit.json'))
for k in ('table', 'law', 'runs', 'bootstrap', 'seed', 'F_model', 'phi', 'models', 'dilation',
          'reduced_model', 'warnings', 'file', 'markdown', 'options'):
    assert k in d, k
assert d['bootstrap'] == 40 and d['seed'] == 3 and d['law'] == 'hooke' and d['runs'] == 72
names = [m['name'] for m in d['models']]
assert names == ['three_term_alpha_fixed', 'three_term', 'pure_power', 'two_power'], names
m = d['models'][0]
for k in ('chi2', 'chi2_per_dof', 'aic', 'bic', 'parameters', 'correlation', 'nlopt'):
    assert k in m, k
assert [s['stage'] for s in m['nlopt']] == ['global', 'local']
assert m['nlopt'][0]['algorithm_id'] == 'G_MLSL_LDS+LN_BOBYQA' and m['nlopt'][0]['evaluations'] > 0
assert m['nlopt'][1]['result_text'] in ('XTOL_REACHED', 'FTOL_REACHED', 'SUCCESS', 'ROUNDOFF_LIMITED')
p = {q['name']: q for q in m['parameters']}
truth = {'c0': 0.035, 'c1': 2.781, 'c2': 1.942, 'beta': 5 / 9}
for k, v in truth.items():
    lo, hi = p[k]['ci95']
    assert lo <= v <= hi, (k, v, lo, hi)
    assert p[k]['paper'] is not None
assert len(m['correlation']) == 16
dl = {q['name']: q for q in d['dilation']['parameters']}
for k, v in {'C1': 5e-3, 'C2': 6e-3}.items():
    lo, hi = dl[k]['ci95']
    assert lo <= v <= hi, (k, v, lo, hi)
assert dl['C1']['paper'] == 1 and dl['C1_phi']['derived'] is True
rm = d['reduced_model']
assert rm['C1'] == dl['C1']['value'] and rm['C2'] == dl['C2']['value'] and 0 < rm['phi'] <= 1
"
check "FIT.h5 complete, NaN-free, with the reduced model" $py -c "
import h5py, numpy as np
f = h5py.File('fit.h5', 'r')
assert f.attrs['schema'] == b'dilatancy.fit/1' or f.attrs['schema'] == 'dilatancy.fit/1'
for k in ('tool', 'dilatancy_version', 'git_hash', 'command_line', 'table', 'law', 'seed', 'options'):
    assert k in f.attrs, k
for g in ('three_term_alpha_fixed', 'three_term', 'pure_power', 'two_power', 'dilation'):
    fit = f['fits'][g]
    assert fit.attrs['fitted'] == 1, g
    for d in ('value', 'ci68_lo', 'ci68_hi', 'ci95_lo', 'ci95_hi', 'on_bound', 'correlation', 'draws'):
        assert d in fit and 'unit' in fit[d].attrs and 'description' in fit[d].attrs, (g, d)
    assert 'global' in fit['nlopt'] and 'result_text' in fit['nlopt']['global'].attrs
for k in ('C1', 'C2', 'phi', 'sigma', 'g', 'c0', 'c1', 'alpha', 'c2', 'beta'):
    assert k in f['reduced_model'].attrs, k
def visit(name, obj):
    if isinstance(obj, h5py.Dataset) and obj.dtype.kind == 'f':
        assert np.all(np.isfinite(obj[()])), name
f.visititems(visit)
"
check "FIT.md has the paper beside the fit" $py -c "
t = open('fit.md').read()
for s in ('0.55 +- 0.03', '2.781', '| c2 |', 'C1_phi', 'AIC', 'G_MLSL_LDS+LN_BOBYQA'):
    assert s in t, s"
check "no partial file left" test ! -e fit.h5.partial -a ! -e fit.md.partial
expect_error "a fit file is not a table" "not a collected table" fit fit.h5 --out refit.h5

"$tool" fit table.h5 --out again.h5 --json "${quick[@]}" --seed 3 >again.json 2>again.err
check "the same seed gives the same numbers" $py -c "
import json
a, b = json.load(open('fit.json')), json.load(open('again.json'))
for m, n in zip(a['models'] + [a['dilation']], b['models'] + [b['dilation']]):
    assert m['parameters'] == n['parameters'], m['name']"
"$tool" fit table.h5 --out other.h5 --json "${quick[@]}" --seed 4 >other.json 2>other.err
check "another seed gives other intervals, the same estimates" $py -c "
import json
a, b = json.load(open('fit.json')), json.load(open('other.json'))
pa, pb = a['dilation']['parameters'][1], b['dilation']['parameters'][1]
assert pa['value'] == pb['value'] and pa['ci68'] != pb['ci68']"

"$tool" fit mixed.h5 --law hertz --out hertz.h5 "${quick[@]}" --models pure_power >hertz.txt 2>hertz.err
check "--law picks the runs of one law" grep -q "law hertz, 36 runs" hertz.txt
check "--models fits only those" $py -c "
import h5py; f = h5py.File('hertz.h5', 'r')
assert f['fits/pure_power'].attrs['fitted'] == 1 and f['fits/three_term'].attrs['fitted'] == 0"

"$tool" fit table.h5 --out plotted.h5 "${quick[@]}" --plot >plot.txt 2>plot.err
check "--plot exit 0" test $? -eq 0
for p in F collapse Uc delta; do
  check "PNG plotted.$p.png" $py -c "assert open('plotted.$p.png', 'rb').read(8) == b'\x89PNG\r\n\x1a\n'"
done

# --- the bound flag ---------------------------------------------------------------------
"$tool" fit table.h5 --out bounded.h5 --json "${quick[@]}" --exponent-max 0.5 --models three_term_alpha_fixed >bounded.json 2>bounded.err
check "an optimum on a bound is flagged and warned about" $py -c "
import json
d = json.load(open('bounded.json'))
m = d['models'][0]
beta = [p for p in m['parameters'] if p['name'] == 'beta'][0]
assert m['any_on_bound'] is True and beta['on_bound'] == 1 and beta['value'] == 0.5, beta
assert any('lies on a bound' in w for w in d['warnings'])"

# --- the reduced model reads the fit ----------------------------------------------------
tool=$model
expect_ok "phase --fit --table" phase --fit fit.h5 --table table.h5 --out phase.h5 --json --n-U 40 --n-gamma 40 --gamma-min 0.5 --gamma-max 500
check "phase uses the fit's parameters and the table's runs" $py -c "
import json, h5py
d = json.load(open('out.txt'))
fit = h5py.File('fit.h5', 'r')['reduced_model'].attrs
for k in ('C1', 'C2', 'phi', 'c0', 'c1', 'alpha', 'c2', 'beta'):
    assert d['parameters'][k] == fit[k], (k, d['parameters'][k], fit[k])
assert d['measured_points'] == 72 and d['fit'] == 'fit.h5'
p = h5py.File('phase.h5', 'r')
assert p['parameters'].attrs['C1'] == fit['C1'] and p['measured/U'].shape == (72,)"
check "phase PNG" $py -c "assert open('phase.png', 'rb').read(8) == b'\x89PNG\r\n\x1a\n'"
expect_ok "a flag overrides the fit" point --fit fit.h5 --C2 0.01 --json
check "--C2 beats --fit" $py -c "
import json; assert json.load(open('out.txt'))['parameters']['C2'] == 0.01"
expect_error "--fit needs a fit file" "not a fit file" phase --fit table.h5 --out x.h5
expect_error "--table needs a collected table" "not a collected table" phase --fit fit.h5 --table fit.h5 --out x.h5
tool=$1
"$tool" fit table.h5 --out nodelta.h5 "${quick[@]}" --delta-threshold 1000 >nodelta.txt 2>&1
tool=$model
expect_error "a fit without C1, C2 cannot drive the model" "has no /reduced_model" point --fit nodelta.h5

finish "fitcmd_cli_test"
