#!/usr/bin/env bash
# The malformed-input corpus (issue 8), run by ctest as cli.corpus: every case of cases.tsv
# gives one of the three tools a bad input — a scene or sweep file (inputs/), a command-line
# value, or a damaged HDF5 file derived by make_bad_files.sh from a small valid run made here
# first — and must be refused cleanly:
#   - exit code 2 (not a crash: 134/139/any signal, not 1, 3 or 4), within $limit seconds
#     (timeout: no hang);
#   - stderr holds exactly one line besides the tool's progress lines (those starting with
#     "sweep: ", "bench: ", "damping-study: " or "precision: "), starting with "TOOL: ", and it
#     contains the case's expected fragment (which names the file/key/dataset, the value and
#     what is allowed);
#   - the case's checks hold: absent:PATH (no output claiming to be complete was left) and
#     same:PATH (a refused input is left byte for byte as it was); and no writer's temporary
#     (*.flush, *.reducing, *.tmp) is left anywhere under the work folder.
# Two positive checks follow the corpus: a scene of 1000 explicit grains runs (its /parameters
# text is past HDF5's 64 KiB attribute limit), and a collected table whose schema attribute is
# a variable-length string (as h5py writes it) is read.
# usage: run_corpus.sh SIM FIT MODEL H5EDIT MAKE_SYNTHETIC_TABLE WORKDIR
set -u
SIM=$1 FIT=$2 MODEL=$3 H5EDIT=$4 SYNTH=$5 W=$6
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
IN=$here/inputs
FX=$W/fx BAD=$W/bad OUT=$W/out LOG=$W/log
limit=${CORPUS_CASE_TIMEOUT:-20}
unset SLURM_ARRAY_TASK_ID  # sim-sweep-point-slurm needs it unset
rm -rf "$W" && mkdir -p "$FX" "$OUT" "$LOG" && cd "$W" || exit 1
start=$(date +%s%N)

die() { echo "FAIL (fixture: $1)"; echo "cli.corpus: 0 passed, 1 failed"; exit 1; }

# --- the valid fixtures --------------------------------------------------------------------------
cp "$IN/tiny_run.toml" "$FX/scene.toml"
"$SIM" run "$FX/scene.toml" --out "$FX/run.h5" --set prepare.cache_dir="$FX/prepared" --quiet \
  >"$LOG/fx_run.out" 2>"$LOG/fx_run.err" || die "the tiny run: $(tail -1 "$LOG/fx_run.err")"
[ "$(ls "$FX/prepared" | wc -l)" -eq 1 ] || die "the tiny run left no single prepared state"
PREP=$(ls "$FX/prepared")
# A killed run: a long run stopped by SIGTERM writes its checkpoint and exits with 130.
"$SIM" run "$FX/scene.toml" --set run.duration=1000 --set prepare.cache_dir="$FX/prepared" \
  --out "$FX/killed.h5" --quiet >"$LOG/fx_killed.out" 2>"$LOG/fx_killed.err" &
killed=$!
for _ in $(seq 600); do [ -e "$FX/killed.h5.partial" ] && break; sleep 0.05; done  # up to 30 s (sanitizers)
sleep 0.3
kill -TERM "$killed"
wait "$killed"
rc=$?
[ "$rc" -eq 130 ] && [ -e "$FX/killed.h5.checkpoint" ] && [ -e "$FX/killed.h5.partial" ] ||
  die "the killed run (exit $rc): $(tail -1 "$LOG/fx_killed.err")"
"$SYNTH" "$FX/table.h5" >"$LOG/fx_table.out" 2>&1 || die "make_synthetic_table"
"$FIT" fit "$FX/table.h5" --out "$FX/fit.h5" --bootstrap 10 --global-evaluations 200 \
  --local-evaluations 300 >"$LOG/fx_fit.out" 2>"$LOG/fx_fit.err" || die "the fit: $(tail -1 "$LOG/fx_fit.err")"
bash "$here/make_bad_files.sh" "$H5EDIT" "$FX" "$BAD" >"$LOG/bad.log" 2>&1 || die "make_bad_files.sh: $(tail -1 "$LOG/bad.log")"
fixtures=$(date +%s%N)

# --- the corpus ----------------------------------------------------------------------------------
passed=0 failed=0
shopt -s globstar nullglob
expand() {  # expand VAR TEXT: the placeholders of an expected fragment or a check list
  local s=$2
  s=${s//'$PREP'/$PREP}
  s=${s//'$IN'/$IN}
  s=${s//'$FX'/$FX}
  s=${s//'$BAD'/$BAD}
  s=${s//'$OUT'/$OUT}
  printf -v "$1" '%s' "$s"
}
fail_case() { failed=$((failed + 1)); echo "FAIL $1: $2"; }

while IFS=$'\t' read -r id command expected checks; do
  [[ -z "$id" || "$id" == \#* ]] && continue
  set -f  # the command's words are not file patterns ("--set grains.x=[1,a]")
  eval "args=($command)"
  set +f
  # Process starts are most of the cost of a case: the bookkeeping below forks nothing.
  expand expected "$expected"
  expand checks "${checks:-}"
  declare -A sums=()
  for c in $checks; do
    [[ $c == same:* ]] && sums[${c#same:}]=$(md5sum <"${c#same:}" 2>/dev/null)
  done
  case_start=${EPOCHREALTIME/./}
  timeout -k 5 "$limit" "${args[@]}" >"$LOG/$id.out" 2>"$LOG/$id.err"
  rc=$?
  case_ms=$(((${EPOCHREALTIME/./} - case_start) / 1000))
  echo "$id $case_ms" >>"$LOG/times.txt"
  [ "$case_ms" -gt 2000 ] && echo "note: $id took $case_ms ms"
  # The message: stderr without the progress lines of sweep, bench, damping-study, precision.
  mapfile -t stderr_lines <"$LOG/$id.err"
  message="" lines=0
  for line in "${stderr_lines[@]}"; do
    [[ "$line" =~ ^(sweep|bench|damping-study|precision)(\ \[rank\ [0-9]+/[0-9]+\])?:\  ]] && continue
    message=$line
    lines=$((lines + 1))
  done
  tool=${args[0]##*/}
  problem=""
  if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then problem="hang: no answer within $limit s"
  elif [ "$rc" -gt 128 ]; then problem="crash: signal $((rc - 128))"
  elif [ "$rc" -ne 2 ]; then problem="exit $rc, expected 2"
  elif [ "$lines" -ne 1 ]; then problem="$lines lines on stderr, expected one"
  elif [[ "$message" != "$tool: "* ]]; then problem="the line does not start with '$tool: '"
  elif [[ "$message" != *"$expected"* ]]; then problem="the line lacks '$expected'"
  fi
  for c in $checks; do
    case $c in
      absent:*) [ -e "${c#absent:}" ] && problem+="${problem:+; }left behind ${c#absent:}" ;;
      same:*) [ "$(md5sum <"${c#same:}" 2>/dev/null)" = "${sums[${c#same:}]}" ] ||
                problem+="${problem:+; }changed ${c#same:}" ;;
    esac
  done
  unset sums
  # No writer's temporary survives a refusal (a resume's .flush copy, a reduction's .reducing).
  leftovers=("$BAD"/**/*.flush "$BAD"/**/*.reducing "$BAD"/**/*.tmp "$OUT"/**/*.flush "$OUT"/**/*.tmp
             "$FX"/**/*.flush "$FX"/**/*.reducing)
  if [ "${#leftovers[@]}" -gt 0 ]; then
    problem+="${problem:+; }left temporaries: ${leftovers[*]}"
    rm -f "${leftovers[@]}"
  fi
  if [ -z "$problem" ]; then passed=$((passed + 1))
  else fail_case "$id" "$problem; stderr: $(head -c 600 "$LOG/$id.err" | tr '\n' '|')"; fi
done <"$here/cases.tsv"
cases=$((passed + failed))

# --- the positive checks ---------------------------------------------------------------------------
# 1000 explicit grains with positions and velocities at full precision: the resolved scene
# text is about 100 KB, past the 64 KiB of a compact HDF5 attribute; the run must store it.
awk 'function list(name, k,   i) {
    printf "%s = [", name
    for (i = 0; i < 1000; i++) {
      if (k == 0) v = (i % 50) * 1.2 + 0.6 + 0.01 * sin(i)
      else if (k == 1) v = int(i / 50) * 1.2 + 1.6 + 0.01 * cos(i)
      else if (k == 2) v = 0.1 * sin(3 * i)
      else if (k == 3) v = 0.1 * cos(5 * i)
      else v = 0
      printf "%s%.17g", (i ? ", " : ""), v
    }
    printf "]\n"
  }
  BEGIN {
  printf "[grains]\n"; list("x", 0); list("y", 1); list("vx", 2); list("vy", 3); list("species", 4)
  printf "[box]\nLx = 60.0\n[walls]\ntop = false\n[prepare]\nenabled = false\n"
  printf "[run]\nduration = 0.02\nsample_dt = 0.01\nsnapshot_dt = 0.01\ncheckpoint_interval = 0.01\n"
}'  >"$W/large_scene.toml"
if "$SIM" run "$W/large_scene.toml" --out "$OUT/large.h5" --quiet >"$LOG/large.out" 2>"$LOG/large.err" &&
   [ -e "$OUT/large.h5" ]; then passed=$((passed + 1))
else fail_case "positive-1000-explicit-grains" "exit $?: $(tail -1 "$LOG/large.err")"; fi
# A collected table whose schema is a variable-length string (h5py's kind) is a valid table.
if "$FIT" fit "$BAD/table_vlen_schema.h5" --out "$OUT/vlen_fit.h5" --bootstrap 10 --global-evaluations 200 \
     --local-evaluations 300 >"$LOG/vlen.out" 2>"$LOG/vlen.err"; then passed=$((passed + 1))
else fail_case "positive-vlen-schema-table" "exit $?: $(tail -1 "$LOG/vlen.err")"; fi

end=$(date +%s%N)
printf 'corpus: %d cases, 2 positive checks, %d failed; fixtures %d ms, cases %d ms\n' \
  "$cases" "$failed" $(((fixtures - start) / 1000000)) $(((end - fixtures) / 1000000))
echo "cli.corpus: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
