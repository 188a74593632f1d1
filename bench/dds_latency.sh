#!/usr/bin/env bash
# The DDS latency benchmark (docs/dds.md): leader state -> followers' commands with 2 and 20 follower
# processes at 50 Hz (bench_dds_latency), beside ddsperf's round trip on the same machine, both over
# Cyclone DDS on loopback with config/cyclonedds-loopback.xml. Not a test: numbers depend on the machine.
#   bench/dds_latency.sh [--processes K] [--multicast | --shm] [BUILD_DIR]   (default build-bench, Release, no sanitizers)
# --processes K starts the followers as K processes of several each (bench_dds_latency --processes;
# docs/dds.md, "Several robots in one process"); default a process per follower.
# --multicast runs both in a network namespace of their own (root) whose lo has multicast on, with
# Cyclone allowed to multicast, so a state read by several processes is one send; the host's own
# network settings are not touched.
# --shm starts an iceoryx RouDi of its own (config/iceoryx-roudi.toml; refused when one runs already)
# and adds config/cyclonedds-shm.xml, so the samples go through shared memory (docs/dds.md, "Shared
# memory on one host"); ddsperf then runs with -L (readers of ignorelocal none, as iceoryx needs) and a
# listener on both sides, as without -L.
set -euo pipefail
cd "$(dirname "$0")/.."
multicast=
shm=
processes=0
if [[ ${1:-} == --processes ]]; then
  processes=${2:?--processes needs a count}
  shift 2
fi
if [[ ${1:-} == --shm ]]; then
  shm=1
  shift
elif [[ ${1:-} == --multicast ]]; then
  multicast=1
  shift
  if [[ -z ${FORMATION_BENCH_NETNS:-} ]]; then
    exec unshare --net env FORMATION_BENCH_NETNS=1 bench/dds_latency.sh --processes "$processes" --multicast "$@"
  fi
  ip link set lo up multicast on
fi
build=${1:-build-bench}
if [[ ! -x $build/bench_dds_latency && ! -x $build/dds/bench_dds_latency ]]; then
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DFORMATION_BUILD_TESTS=OFF >/dev/null
  cmake --build "$build" -j"$(nproc)" --target bench_dds_latency formation_cli
fi
bench=$build/dds/bench_dds_latency
[[ -x $bench ]] || bench=$build/bench_dds_latency
export CYCLONEDDS_URI=${CYCLONEDDS_URI:-file://$PWD/config/cyclonedds-loopback.xml}
[[ -z $multicast ]] || CYCLONEDDS_URI+=",<General><AllowMulticast>true</AllowMulticast></General>"
seconds=${SECONDS_PER_RUN:-20}
roudi=
pong=
stop() {
  [[ -z $pong ]] || { kill "$pong" 2>/dev/null || true; wait "$pong" 2>/dev/null || true; }
  [[ -z $roudi ]] || { kill "$roudi" 2>/dev/null || true; wait "$roudi" 2>/dev/null || true; }
}
trap stop EXIT
local_flag=()
trigger=()
if [[ -n $shm ]]; then
  command -v iox-roudi >/dev/null || { echo "dds_latency: --shm needs iox-roudi (Debian package iceoryx)"; exit 1; }
  roudi_log=$(mktemp)
  iox-roudi -c config/iceoryx-roudi.toml >"$roudi_log" 2>&1 &
  roudi=$!
  for _ in $(seq 50); do grep -q "RouDi is ready" "$roudi_log" && break; kill -0 "$roudi" 2>/dev/null || break; sleep 0.1; done
  grep -q "RouDi is ready" "$roudi_log" || { cat "$roudi_log"; echo "dds_latency: iox-roudi did not start"; exit 1; }
  rm -f "$roudi_log"
  CYCLONEDDS_URI+=",file://$PWD/config/cyclonedds-shm.xml"
  export FORMATION_DDS_SHARED_MEMORY=1
  local_flag=(-L)
  trigger=(listener)
fi

echo "== formation: leader state -> follower cmd_vel (one way plus the follower's control step)"
"$bench" --followers 2,20 --processes "$processes" --rate 50 --seconds "$seconds"

echo "== ddsperf: ping-pong round trip at 50 Hz, 12-byte samples, same configuration (one way ~ half)"
domain=$((100 + $$ % 100))
ddsperf "${local_flag[@]}" -D $((seconds + 3)) -i "$domain" pong "${trigger[@]}" >/dev/null 2>&1 &
pong=$!
sleep 1
# ddsperf prints one line per second with the percentiles of that second's 50 round trips; summarise
# the lines after the first: the median of the per-second medians and p90s, the median and worst p99.
# With -L the ping process also answers its own pings: only the lines of the pong process's answers
# (host:pid of the other process) count.
# (Over shared memory ddsperf ends by SIGTERM, exit 143, after its last line; its lines are what counts.)
lines=$({ ddsperf "${local_flag[@]}" -D "$seconds" -i "$domain" ping 50Hz "${trigger[@]}" 2>&1 || true; } 2>/dev/null |
        grep -E " size [0-9]+ mean " || true)
self=$(sed -nE '1s/^\[([0-9]+)\].*/\1/p' <<<"$lines")
lines=$({ grep -v -E " [^ ]+:$self " <<<"$lines" || true; } | tail -n +2)
column() { sed -E "s/.* $1 ([0-9.]+)us.*/\1/" <<<"$lines" | sort -g; }
middle() { local values; values=$(column "$1"); sed -n "$(( ($(wc -l <<<"$values") + 1) / 2 ))p" <<<"$values"; }
[[ -n $lines ]] || { echo "ddsperf: no samples"; exit 1; }
echo "ddsperf round trip at 50 Hz over $(wc -l <<<"$lines") s: median $(middle '50%') us, p90 $(middle '90%') us," \
     "p99 $(middle '99%') us (worst second's p99 $(column '99%' | tail -n 1) us)"
