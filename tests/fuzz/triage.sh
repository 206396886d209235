#!/usr/bin/env bash
# Which code a fuzz finding is in: replays ARTIFACT with the harness BINARY and prints
# "libhdf5: <first frame>" when the report's first frame outside the sanitizer runtime is in
# Debian's libhdf5 (a bug of HDF5 1.10.8 on a corrupt file, which no check of ours before the
# call can see), else "ours: <first frame>". A hang is replayed under libFuzzer's 20 s alarm,
# whose stack says where it hung. A finding without a stack (a harness abort on an unexpected
# exception, a UBSan report: libhdf5 is not instrumented) is ours. A replay that times out with
# whole stacks is made again with the fast unwinder (below).
#   usage: tests/fuzz/triage.sh BINARY ARTIFACT
set -u
binary=$1
artifact=$2
# replay UNWIND: the harness on the artifact, its report and exit status.
replay() {
  report=$(ASAN_OPTIONS="detect_leaks=1:fast_unwind_on_malloc=$1:malloc_context_size=40:allocator_may_return_null=0" \
           UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
           timeout 90 "$binary" -timeout=20 -rss_limit_mb=2048 -malloc_limit_mb=2048 "$artifact" 2>&1)
  status=$?
}
# Whole stacks (libhdf5 has no frame pointers).
replay 0
# Unwinding every malloc whole is slow: a file that makes libhdf5 allocate tens of millions of
# blocks reaches the 20 s alarm before the RSS limit, and would read as a hang of ours. Such a
# replay is made again with the fast unwinder, and that report is the one triaged.
if printf '%s\n' "$report" | grep -q 'libFuzzer: timeout'; then
  first_report=$report first_status=$status
  replay 1
  if printf '%s\n' "$report" | grep -q 'libFuzzer: timeout'; then report=$first_report status=$first_status; fi
fi
if [ "$status" -eq 0 ]; then echo "not reproduced"; exit 0; fi
if [ "$status" -eq 124 ]; then echo "ours: hang (more than 90 s, no stack)"; exit 0; fi
# libFuzzer's RSS limit: the report's stack is whichever malloc crossed the line, not the
# code that holds the memory; such a finding needs a look by hand (scripts/fuzz counts it).
if printf '%s\n' "$report" | grep -q 'libFuzzer: out-of-memory (used:'; then
  echo "undetermined: RSS limit reached (no culprit stack; replay it with the release replay tool)"
  exit 0
fi
# The first frame outside the sanitizer and fuzzer runtimes, operator new and libc (abort,
# assert, and the string functions ASan intercepts: strdup, memcpy, ...).
frame=$(printf '%s\n' "$report" | grep -E '^ +#[0-9]+ ' |
        grep -vE ' in (malloc|calloc|realloc|free|operator new|operator delete|__asan|__interceptor|__sanitizer|__lsan|__ubsan|fuzzer::|abort|raise|__assert|__pthread_kill|__mem|__str)| in (str|mem)[a-z]* |libc\.so|sysdeps/' |
        head -1 | sed -E 's/^ +#[0-9]+ 0x[0-9a-f]+ //; s/ \(BuildId.*//')
case "$frame" in
  *libhdf5*) echo "libhdf5: $frame" ;;
  *libtomlplusplus*|*toml++/impl*) echo "toml++: $frame" ;;
  # No frame outside the runtimes (a hang's alarm may land on libFuzzer's own thread): the
  # report's first frames, so that CI's log, the only thing a remote run leaves, says where.
  "") echo "ours: $(printf '%s\n' "$report" | grep -m1 -E 'ERROR|runtime error|fuzz harness' || echo "no stack"); frames: $(
        printf '%s\n' "$report" | grep -E '^ +#[0-9]+ ' | head -24 | sed -E 's/^ +#[0-9]+ 0x[0-9a-f]+ in //; s/ \(BuildId.*//; s/ \/[^ ]*$//' | paste -sd'<')" ;;
  *) echo "ours: $frame" ;;
esac
