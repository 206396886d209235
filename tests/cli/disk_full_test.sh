#!/usr/bin/env bash
# Disk full and unwritable folders (issue 8, docs/reliability.md), on tmpfs mounts of a few
# sizes: a run that runs out of space stops with exit 4 and one line naming the file and "No
# space left on device", leaves its last checkpoint intact and nothing that looks complete,
# and resumes, once there is room (the mount made bigger, or the folder copied elsewhere), to
# a file bitwise equal to an uninterrupted run. A read-only folder is refused before anything
# is computed. Needs root and mount (CI runs as root); otherwise exits 77 (ctest: skipped).
# usage: disk_full_test.sh DILATANCY-SIM WORKDIR
set -u
tool=$1
work=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
source "$here/lib.sh"
if [ "$(id -u)" -ne 0 ]; then
  echo "SKIP: not root (the test mounts tmpfs file systems)"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
mkdir probe
if ! mount -t tmpfs -o size=64k tmpfs probe 2>probe.err; then
  echo "SKIP: mount -t tmpfs is not permitted here: $(cat probe.err)"
  exit 77
fi
umount probe
mounts=()
cleanup() { for m in "${mounts[@]}"; do umount "$m" 2>/dev/null; done; }
trap cleanup EXIT
mount_tmpfs() {  # mount_tmpfs DIR SIZE [OPTIONS]
  mkdir -p "$1" && mount -t tmpfs -o "size=$2${3:+,$3}" tmpfs "$1" && mounts+=("$1")
}
started=$SECONDS

# The kill test's scene: 10 time units, a checkpoint every 0.2; the complete file is about
# 1.1 MB, and each flush copies the partial file, so it needs about twice that while it runs.
args=(run --quiet --set grains.N=60 --set box.Lx=6 --set run.duration=10
      --set run.checkpoint_interval=0.2 --set run.snapshot_dt=2)
mkdir ref
"$tool" "${args[@]}" --out ref/run.h5 >/dev/null 2>ref.err
check "uninterrupted run: exit 0" test $? -eq 0

# stops_full NAME: the run in NAME/ ended with exit 4 and one line naming a file in NAME/ and
# the disk being full, and left no complete-looking or temporary file.
stops_full() {
  local name=$1 rc=$2
  check "$name: exit 4" test "$rc" -eq 4
  check "$name: one line naming the file and the full disk" bash -c "
    [ \$(wc -l <$name.err) -eq 1 ] && grep -q 'dilatancy-sim: $name/[^ ]*: .*No space left on device' $name.err"
  check "$name: no complete-looking file" test ! -e "$name/run.h5"
  check "$name: no temporary file left taking the space" \
    test ! -e "$name/run.h5.partial.flush" -a ! -e "$name/run.h5.checkpoint.tmp"
  echo "  $name: $(cat "$name.err")"
}

# Mid-run, at a few sizes: the disk fills while staging a flush, appending, or closing.
for size in 300k 600k 1000k; do
  name=full$size
  mount_tmpfs "$name" "$size"
  "$tool" "${args[@]}" --out "$name/run.h5" >/dev/null 2>"$name.err"
  stops_full "$name" $?
  check "$name: a checkpoint and its partial file are left" test -s "$name/run.h5.checkpoint" -a -s "$name/run.h5.partial"
  check "$name: the message says the checkpoint is intact" grep -q "the last checkpoint $name/run.h5.checkpoint is intact" "$name.err"
  cp -a "$name" "roomy$size"
  "$tool" "${args[@]}" --out "roomy$size/run.h5" --resume >/dev/null 2>"roomy$size.err"
  check "$name: copied to a roomy folder, the resume exits 0" test $? -eq 0
  check "$name: ... and ends bitwise equal to the uninterrupted run" $py "$here/same_run.py" ref/run.h5 "roomy$size/run.h5"
done

# The same in place, after making the mount bigger.
mount -o remount,size=16m full600k
"$tool" "${args[@]}" --out full600k/run.h5 --resume >/dev/null 2>grown.err
check "mount grown to 16 MB: the resume in place exits 0" test $? -eq 0
check "... and ends bitwise equal to the uninterrupted run" $py "$here/same_run.py" ref/run.h5 full600k/run.h5

# Too small for the run file's header (after the packing) and for the packing itself.
for size in 8k 24k; do
  name=header$size
  mount_tmpfs "$name" "$size"
  "$tool" "${args[@]}" --out "$name/run.h5" >/dev/null 2>"$name.err"
  stops_full "$name" $?
  check "$name: no half-written partial file" test ! -e "$name/run.h5.partial"
  check "$name: the packing is whole or absent" bash -c "
    ! compgen -G '$name/prepared/*.partial' >/dev/null &&
    for f in $name/prepared/*.h5; do [ ! -e \"\$f\" ] || $py -c \"import h5py; h5py.File('\$f')['q'][()]\" || exit 1; done"
done

# The checkpoint write itself: 2000 grains dropped without a packing or a piston make a
# checkpoint (141 kB) larger than what the first flush adds, so at 320 kB the first checkpoint
# is the write that fails; its .tmp is removed. (A later checkpoint never fails first here:
# each flush needs twice the partial file, more than a checkpoint beside it.)
name=checkpoint320k
mount_tmpfs "$name" 320k
"$tool" run --quiet --set grains.N=2000 --set box.Lx=40 --set prepare.enabled=false --set walls.top=false \
  --set run.duration=0.3 --set run.checkpoint_interval=0.01 --set run.snapshot_dt=1000 \
  --out "$name/run.h5" >/dev/null 2>"$name.err"
stops_full "$name" $?
check "$name: the failing write was the checkpoint's" grep -q "$name/run.h5.checkpoint.tmp: .*No space left on device" "$name.err"

# --- read-only folders ------------------------------------------------------------------------
mount_tmpfs ro 1m ro
"$tool" "${args[@]}" --out ro/run.h5 >ro.out 2>ro.err
rc=$?
echo "  read-only: $(cat ro.err)"
check "read-only folder: exit 4" test "$rc" -eq 4
check "read-only folder: one line naming the folder and the reason" \
  bash -c "[ \$(wc -l <ro.err) -eq 1 ] && grep -q 'ro/run.h5: cannot write in folder ro: Read-only file system' ro.err"
check "read-only folder: refused before anything is computed (nothing printed)" test ! -s ro.out

# A run stopped by SIGTERM, its folder then made read-only: the resume is refused the same
# way, the checkpoint stays, and resumes once the folder is writable again.
mount_tmpfs later 16m
"$tool" "${args[@]}" --out later/run.h5 >/dev/null 2>&1 &
pid=$!
for _ in $(seq 600); do [ -e later/run.h5.checkpoint ] && break; sleep 0.05; done
kill -TERM $pid
wait $pid
check "SIGTERM: exit 130" test $? -eq 130
mount -o remount,ro later
"$tool" "${args[@]}" --out later/run.h5 --resume >/dev/null 2>later.err
rc=$?
check "resume in a read-only folder: exit 4" test "$rc" -eq 4
check "... naming the folder" grep -q 'later/run.h5: cannot write in folder later: Read-only file system' later.err
check "... the checkpoint is still there" test -s later/run.h5.checkpoint
mount -o remount,rw later
"$tool" "${args[@]}" --out later/run.h5 --resume >/dev/null 2>later2.err
check "writable again: the resume exits 0" test $? -eq 0
check "... and ends bitwise equal to the uninterrupted run" $py "$here/same_run.py" ref/run.h5 later/run.h5

echo "disk_full: $((SECONDS - started)) s"
finish disk_full
