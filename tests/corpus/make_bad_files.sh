#!/usr/bin/env bash
# Derives the damaged HDF5 inputs of the corpus (cases.tsv) from the valid fixtures that
# run_corpus.sh made in FX: every file is a copy of a real one with one thing wrong — cut
# short with truncate, an attribute or dataset changed, removed or of the wrong type (with
# h5_edit, this folder's C++ helper; no h5py, no HDF5 command-line tools), or a file of
# another kind under the expected name.
# usage: make_bad_files.sh H5EDIT FX BAD
set -eu
edit=$1
fx=$2
bad=$3
mkdir -p "$bad"
cd "$bad"
text=$fx/../text.txt
printf 'this is a text file, not HDF5\n' >"$text"
half() { truncate -s $(($(stat -c %s "$1") / 2)) "$1"; }
copy() { cp "$1" "$2"; }  # copy SOURCE NAME

# --- fit files (dilatancy-model --fit) ----------------------------------------------------------
copy "$fx/fit.h5" fit_truncated.h5 && half fit_truncated.h5
copy "$fx/fit.h5" fit_C1_nan.h5 && "$edit" fit_C1_nan.h5 attr-double /reduced_model C1 nan
copy "$fx/fit.h5" fit_phi_range.h5 && "$edit" fit_phi_range.h5 attr-double /reduced_model phi 2
copy "$fx/fit.h5" fit_no_phi.h5 && "$edit" fit_no_phi.h5 attr-delete /reduced_model phi
copy "$fx/fit.h5" fit_C2_string.h5 && "$edit" fit_C2_string.h5 attr-str /reduced_model C2 large
copy "$fx/fit.h5" fit_no_reduced_model.h5 && "$edit" fit_no_reduced_model.h5 delete /reduced_model
copy "$fx/fit.h5" fit_version.h5 && "$edit" fit_version.h5 attr-str / schema dilatancy.fit/9

# --- collected tables (dilatancy-fit fit, dilatancy-model phase --table) ------------------------
copy "$fx/table.h5" table_truncated.h5 && half table_truncated.h5
copy "$fx/table.h5" table_short_U.h5 && "$edit" table_short_U.h5 doubles /points/U 1,2,3
rows=$("$edit" "$fx/table.h5" length /points/U)
strings=$(yes fast | head -n "$rows" | paste -sd,)
copy "$fx/table.h5" table_U_strings.h5 && "$edit" table_U_strings.h5 strings /points/U "$strings"
copy "$fx/table.h5" table_no_mean_delta.h5 && "$edit" table_no_mean_delta.h5 delete /points/mean_delta
copy "$fx/table.h5" table_version.h5 && "$edit" table_version.h5 attr-str / schema dilatancy.collected/2
copy "$fx/table.h5" table_vlen_foreign.h5 && "$edit" table_vlen_foreign.h5 attr-vlen / schema my.table/1
copy "$fx/table.h5" table_no_uc.h5 && "$edit" table_no_uc.h5 delete /uc
copy "$fx/table.h5" table_U_nan.h5 && "$edit" table_U_nan.h5 set-double /points/U 4 nan
copy "$fx/table.h5" table_gamma_negative.h5 && "$edit" table_gamma_negative.h5 set-double /points/gamma 0 -5
# A table of no rows: every column emptied (numbers, then the text columns).
copy "$fx/table.h5" table_empty.h5
for column in U gamma seed mean_delta mean_delta_error n_effective f_mean f_mean_error F x phi \
              rest_height sigma g P P0 N Lx f_peak f_max layer_thickness transient_end \
              steady_duration warning_count; do
  "$edit" table_empty.h5 doubles "/points/$column" ""
done
for column in law file reduction_options; do "$edit" table_empty.h5 strings "/points/$column" ""; done
# Not malformed: h5py writes its string attributes variable-length; a reader must take them.
copy "$fx/table.h5" table_vlen_schema.h5 && "$edit" table_vlen_schema.h5 attr-vlen / schema dilatancy.collected/1

# --- run files (dilatancy-fit reduce) -------------------------------------------------------------
run=$fx/run.h5
copy "$run" run_truncated.h5 && half run_truncated.h5
copy "$run" run_truncated_1k.h5 && truncate -s 1000 run_truncated_1k.h5
: >empty.h5
copy "$fx/prepared/$(ls "$fx/prepared")" prepared_copy.h5
copy "$run" run_schema_v2.h5 && "$edit" run_schema_v2.h5 attr-str / schema dilatancy.run/2
copy "$run" run_schema_vlen_v2.h5 && "$edit" run_schema_vlen_v2.h5 attr-vlen / schema dilatancy.run/2
copy "$run" run_incomplete.h5 && "$edit" run_incomplete.h5 attr-int / complete 0
copy "$run" run_no_complete.h5 && "$edit" run_no_complete.h5 attr-delete / complete
copy "$run" run_complete_string.h5 && "$edit" run_complete_string.h5 attr-str / complete yes
copy "$run" run_no_delta.h5 && "$edit" run_no_delta.h5 delete /observables/delta
copy "$run" run_delta_nan.h5 && "$edit" run_delta_nan.h5 set-double /observables/delta/value 50 nan
copy "$run" run_delta_inf.h5 && "$edit" run_delta_inf.h5 set-double /observables/delta/value 3 inf
copy "$run" run_time_nan.h5 && "$edit" run_time_nan.h5 set-double /observables/delta/time 10 nan
copy "$run" run_time_short.h5 && "$edit" run_time_short.h5 doubles /observables/delta/time 0,0.01,0.02
copy "$run" run_time_backwards.h5 && "$edit" run_time_backwards.h5 set-double /observables/delta/time 1 -1
copy "$run" run_delta_strings.h5 && "$edit" run_delta_strings.h5 strings /observables/delta/value a,b,c
copy "$run" run_profile_short.h5 && "$edit" run_profile_short.h5 doubles /observables/profiles/vx/value 1,2,3
copy "$run" run_gamma_string.h5 && "$edit" run_gamma_string.h5 attr-str /parameters/contact gamma ten
copy "$run" run_gamma_nan.h5 && "$edit" run_gamma_nan.h5 attr-double /parameters/contact gamma nan
copy "$run" run_U_nan.h5 && "$edit" run_U_nan.h5 attr-double /parameters/shear U nan
copy "$run" run_no_parameters.h5 && "$edit" run_no_parameters.h5 delete /parameters
copy "$run" run_reduction_foreign.h5 && "$edit" run_reduction_foreign.h5 group /reduction

# --- a killed run: its checkpoint and .partial (dilatancy-sim run --resume) ----------------------
resume_case() {  # resume_case NAME: a folder with copies of the killed run's two files
  mkdir -p "$1"
  cp "$fx/killed.h5.partial" "$fx/killed.h5.checkpoint" "$1/"
}
ckpt=killed.h5.checkpoint
part=killed.h5.partial
resume_case resume_scene
resume_case resume_text && cp "$text" resume_text/$ckpt
resume_case resume_trunc && half resume_trunc/$ckpt
resume_case resume_kind && "$edit" resume_kind/$ckpt attr-str / kind dilatancy.checkpoint/0
resume_case resume_isrun && cp "$run" resume_isrun/$ckpt
resume_case resume_noq && "$edit" resume_noq/$ckpt delete /arrays/q
resume_case resume_qshort && "$edit" resume_qshort/$ckpt doubles /arrays/q 1,2,3
resume_case resume_qnan && "$edit" resume_qnan/$ckpt set-double /arrays/q 5 nan
resume_case resume_noacc && "$edit" resume_noacc/$ckpt delete /arrays/account
resume_case resume_nostep && "$edit" resume_nostep/$ckpt attr-delete /integers step
resume_case resume_stepneg && "$edit" resume_stepneg/$ckpt attr-int /integers step -7
resume_case resume_stepstr && "$edit" resume_stepstr/$ckpt attr-str /integers step many
resume_case resume_nopartial && rm resume_nopartial/$part
resume_case resume_ptext && cp "$text" resume_ptext/$part
resume_case resume_ptrunc && half resume_ptrunc/$part
resume_case resume_pschema && "$edit" resume_pschema/$part attr-str / schema dilatancy.prepared/1
resume_case resume_pshort && "$edit" resume_pshort/$part doubles /observables/delta/time 0,0.01
resume_case resume_pnoobs && "$edit" resume_pnoobs/$part delete /observables

# --- prepared states (prepare.cache_dir/prepared-HASH.h5) ------------------------------------------
prep=$(ls "$fx/prepared")
prepared_case() {  # prepared_case NAME: a cache folder holding a copy of the prepared state
  mkdir -p "$1"
  cp "$fx/prepared/$prep" "$1/"
}
prepared_case prep_text && cp "$text" prep_text/$prep
prepared_case prep_trunc && half prep_trunc/$prep
prepared_case prep_schema && "$edit" prep_schema/$prep attr-str / schema dilatancy.prepared/2
prepared_case prep_isrun && cp "$run" prep_isrun/$prep
prepared_case prep_qnan && "$edit" prep_qnan/$prep set-double /q 3 nan
prepared_case prep_qshort && "$edit" prep_qshort/$prep doubles /q 1,2,3
prepared_case prep_norest && "$edit" prep_norest/$prep attr-delete / rest_height
prepared_case prep_restnan && "$edit" prep_restnan/$prep attr-double / rest_height nan
prepared_case prep_nokey && "$edit" prep_nokey/$prep attr-delete / key
prepared_case prep_nov && "$edit" prep_nov/$prep delete /v

# --- a sweep folder without runs ---------------------------------------------------------------------
mkdir -p collect_no_runs && cp "$text" collect_no_runs/notes.txt
