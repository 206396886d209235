#!/usr/bin/env bash
# End-to-end checks of dilatancy-model as a user meets it: bad input is refused with exit
# code 2 and a one-line message naming the key, the value and what is allowed; no output
# file is left looking complete; --json prints one parseable JSON object; files are written.
# usage: model_cli_test.sh PATH/TO/dilatancy-model WORKDIR
set -u
tool=$1
work=$2
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lib.sh"
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1

expect_error "negative C1" "--C1 = -1: expected a finite number > 0" point --C1 -1
expect_error "NaN phi" "--phi = nan: expected a number in (0, 1]" point --phi nan
expect_error "phi above 1" "--phi = 1.5: expected a number in (0, 1]" point --phi 1.5
expect_error "phi zero" "--phi = 0: expected a number in (0, 1]" point --phi 0
expect_error "negative gamma" "--gamma = -3" point --gamma -3
expect_error "inf U" "--U = inf" point --U inf
expect_error "garbage number" "--sigma = 1x" point --sigma 1x
expect_error "inverted grid" "expected U_min < U_max" phase --U-min 10 --U-max 1 --out inv.h5
expect_error "empty grid" "--n-U = 1: expected an integer in [2, 100000]" phase --n-U 1 --out empty.h5
expect_error "misspelt flag" "did you mean --gamma?" point --gama 3
expect_error "unknown command" "did you mean phase?" phse
expect_error "missing config" "no such configuration file" point --config nope.toml
printf '[model]\nC1 = 2\nphii = 0.5\n' >bad_key.toml
expect_error "misspelt TOML key" "unknown key model.phii; did you mean model.phi?" point --config bad_key.toml
printf '[modle]\nC1 = 2\n' >bad_table.toml
expect_error "misspelt TOML table" "did you mean [model]?" point --config bad_table.toml
printf '[model]\nC2 = "two"\n' >bad_type.toml
expect_error "wrong TOML type" "model.C2 in bad_type.toml = 'two' (a string): expected a finite number > 0" point --config bad_type.toml
printf '[grid]\nn_gamma = 0\n' >bad_grid.toml
expect_error "TOML grid size" "grid.n_gamma in bad_grid.toml = 0: expected an integer in [2, 100000]" phase --config bad_grid.toml
expect_error "missing --out value" "--out: missing value" phase --out
check "no partial phase output left" test ! -e inv.h5 -a ! -e inv.h5.partial -a ! -e empty.h5

# F(x) <= 0 somewhere on the grid: a numerical refusal (exit 3), and no file under the name.
"$tool" phase --c0 -1 --c1 0 --c2 0 --out neg.h5 --no-plot >/dev/null 2>err.txt
rc=$?
check "F<=0 refused with exit 3" test "$rc" -eq 3
check "F<=0 message names F" grep -q "F(x) = -1" err.txt
check "F<=0 leaves no file" test ! -e neg.h5 -a ! -e neg.h5.partial

# A config file and flags together: the flag wins, the file's value is echoed.
printf '[model]\nC1 = 2\nC2 = 3\n[point]\nU = 20\n' >good.toml
expect_ok "config + flag" point --config good.toml --C2 4 --json
check "effective values echoed" grep -q '"C1":2,"C2":4' out.txt
check "point from file" grep -q '"U":20,' out.txt
check "point JSON parses" /usr/bin/python3 -c "import json,sys; d=json.load(open('out.txt')); assert d['delta_minus'] is not None and len(d['roots'])==3"

expect_ok "below U_c JSON" point --U 0.5 --gamma 10 --json
check "below U_c: delta_minus null, one root" /usr/bin/python3 -c "import json; d=json.load(open('out.txt')); assert d['delta_minus'] is None and d['delta_plus']==0 and len(d['roots'])==1 and d['dlndelta_dlnU'] is None"

expect_ok "phase" phase --n-U 20 --n-gamma 10 --out small.h5 --json
check "phase wrote HDF5 and PNG" test -s small.h5 -a -s small.png -a ! -e small.h5.partial -a ! -e small.png.partial
check "phase JSON parses" /usr/bin/python3 -c "import json; d=json.load(open('out.txt')); assert d['n_U']==20 and d['parameters']['n_gamma']==10"
check "phase HDF5 has attributes and units" /usr/bin/python3 -c "
import h5py
f = h5py.File('small.h5', 'r')
assert f.attrs['schema'] == b'dilatancy.phase_diagram/1' or f.attrs['schema'] == 'dilatancy.phase_diagram/1'
assert 'dilatancy_version' in f.attrs and 'git_hash' in f.attrs
assert f['parameters'].attrs['C1'] == 1.0 and f['parameters'].attrs['n_U'] == 20
for name in ['delta_plus', 'delta_minus', 'dlndelta_dlnU', 'dlndelta_dlngamma', 'asymptote']:
    d = f['phase'][name]
    assert d.shape == (10, 20) and 'unit' in d.attrs and 'description' in d.attrs
"
expect_ok "scan" scan --gamma 5 --n-U 30 --out scan.h5
check "scan wrote HDF5 and PNG" test -s scan.h5 -a -s scan.png
expect_ok "scan json" scan --gamma 5 --n-U 30 --json
check "scan JSON parses" /usr/bin/python3 -c "import json; d=json.load(open('out.txt')); assert len(d['points'])==30"
expect_ok "universal" universal --n-u 50 --out universal.h5
check "universal wrote HDF5 and PNG" test -s universal.h5 -a -s universal.png
expect_ok "bench json" bench --repeat 2 --json
check "bench JSON parses" /usr/bin/python3 -c "import json; d=json.load(open('out.txt')); assert d['cases'][0]['points']==40000"

# The pictures are drawn again by hand from the files (the scripts stand alone).
check "phase script by hand" /usr/bin/python3 "$(dirname "$0")/../../reduced-model/plots/phase_diagram.py" small.h5 again.png
check "by-hand PNG" test -s again.png

# The shipped example configurations run, and the flipped sign reaches the model.
examples="$(dirname "$0")/../../examples/00_reduced_model"
expect_ok "example paper.toml" point --config "$examples/paper.toml" --json
check "paper example is the default" /usr/bin/python3 -c "import json; d=json.load(open('out.txt')); assert abs(d['delta_plus']-57.39670956884062)<1e-12"
expect_ok "example flipped_c2.toml" point --config "$examples/flipped_c2.toml" --json
check "flipped example flips c2" grep -q '"c2":-1.942' out.txt

finish "model CLI"
