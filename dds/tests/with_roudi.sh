#!/bin/sh
# Runs a command beside an iceoryx RouDi daemon of its own (Cyclone's shared memory, docs/dds.md,
# "Shared memory on one host"):  with_roudi.sh ROUDI_CONFIG COMMAND...
# In a mount namespace of its own whose /dev/shm is a fresh tmpfs and whose /tmp is an overlay of the
# host's (iceoryx keeps its shared memory in /dev/shm, its sockets and its lock in /tmp), so it meets
# neither a RouDi of the host nor another test's, while a build or checkout under /tmp stays readable;
# what the command writes under /tmp goes with the namespace. Exits 77 (the test is skipped) when
# iox-roudi is missing or no mount namespace or overlay can be made.
if [ "$1" != "--inside" ]; then
  command -v iox-roudi >/dev/null || { echo "with_roudi: no iox-roudi (Debian package iceoryx): skipped"; exit 77; }
  unshare --mount true 2>/dev/null || { echo "with_roudi: cannot create a mount namespace: skipped"; exit 77; }
  exec unshare --mount --propagation private "$0" --inside "$@"
fi
shift
set -e
config=$1
shift
mount -t tmpfs tmpfs /dev/shm
mount -t tmpfs tmpfs /mnt
mkdir /mnt/upper /mnt/work
mount -t overlay overlay -o lowerdir=/tmp,upperdir=/mnt/upper,workdir=/mnt/work /tmp 2>/dev/null ||
  { echo "with_roudi: cannot overlay /tmp: skipped"; exit 77; }
iox-roudi -c "$config" >/tmp/roudi.log 2>&1 &
roudi=$!
tries=0
until grep -q "RouDi is ready" /tmp/roudi.log 2>/dev/null; do
  tries=$((tries + 1))
  if [ $tries -gt 100 ] || ! kill -0 $roudi 2>/dev/null; then
    cat /tmp/roudi.log
    echo "with_roudi: iox-roudi did not start"
    exit 1
  fi
  sleep 0.1
done
set +e
"$@"
status=$?
kill $roudi
wait $roudi
exit $status
