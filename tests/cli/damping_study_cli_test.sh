#!/usr/bin/env bash
# dilatancy-sim damping-study --quick end to end (docs/numerics.md "Damping-dominated scenes"):
# bad input is refused with exit 2; the quick study runs both damping-dominated scenes (ARKODE
# IMEX against the sub-stepped half-step Verlet), prints JSON whose figures make sense, and
# writes the markdown and HDF5 report (no NaN in it).
# usage: damping_study_cli_test.sh PATH/TO/dilatancy-sim WORKDIR
set -u
tool=$1
work=$2
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

expect_error "unknown option" "--quik" damping-study --quik
expect_error "Hertz refused" "the study is for the unclipped Hookean law" damping-study --quick --out bad --set contact.law=hertz

expect_ok "quick study" damping-study --quick --json --out study
check "report files" test -s study/damping_study.md -a -s study/damping_study.h5
check "no partial files" test ! -e study/damping_study.md.partial -a ! -e study/damping_study.h5.partial
check "JSON figures" $py -c "
import json, math
r = json.load(open('out.txt'))
assert r['quick'] and [s['gamma'] for s in r['scenes']] == [2e4, 1e5], r['scenes']
for s in r['scenes']:
    runs = {x['label']: x for x in s['runs']}
    # explicit at the grain step is past its limit at both (the point of the study) ...
    assert not runs['HS n=1']['completed'], runs['HS n=1']
    # ... and the run's own automatic sub-step count is stable and accurate to < 1e-3 sigma1
    auto = runs['HS n=%d' % s['substeps_auto']]
    assert auto['completed'] and auto['error_rms'] < 1e-3, auto
    assert s['substeps_min_completed'] <= s['substeps_auto'], s
    # every IMEX run that completed used the Krylov solver and is accurate to < 1e-2 sigma1
    for x in s['runs']:
        if x['family'] == 'imex' and x['completed']:
            assert x['jacobian_products'] > 0 and x['error_rms'] < 1e-2, x
    rows = [e for e in s['equal_error'] if e['imex_reached']]
    assert rows and all(e['ratio_passes'] > 0 and math.isfinite(e['ratio_cpu']) for e in rows), s['equal_error']
"
check "HDF5 without NaN" $py -c "
import h5py, numpy as np
f = h5py.File('study/damping_study.h5')
assert f.attrs['schema'] in (b'dilatancy.damping_study/1', 'dilatancy.damping_study/1')
for name in ('scene_0', 'scene_1'):
    g = f[name]
    for d in ('error_rms', 'error_max', 'cpu_seconds', 'force_passes'):
        assert np.all(np.isfinite(g[d][()])), (name, d)
    assert len(g['label']) == len(g['error_rms'])
"
finish damping_study_cli
