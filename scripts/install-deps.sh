#!/usr/bin/env bash
# Installs what the project needs on Debian 12 and nothing else; safe to run again (it only installs
# what is missing). Needs root or sudo for apt-get.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake pkg-config libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
          libgtest-dev libgmock-dev libbenchmark-dev cyclonedds-dev cyclonedds-tools libssl-dev chromium
          libfastrtps-dev libfastcdr-dev fastddsgen default-jre-headless iproute2 libzstd-dev zlib1g-dev
          libhwy-dev librandom123-dev libtbb-dev iceoryx)
# Fast DDS and fastddsgen: the cross-vendor tests' stand-in for a ROS 2 node on rmw_fastrtps. fastddsgen
# is a Java program whose dependencies bring a JRE only through alternatives, so one is named here;
# iproute2 (ip) sets up the tests' network namespaces (dds/tests/in_netns.sh). libzstd and zlib: the
# MCAP recordings' chunks and CRCs. Highway and Random123: the simulator's SIMD kernels and their
# counter-based random numbers (docs/design.md, "The data-parallel core"); oneTBB the team of threads that
# steps them. iceoryx: its RouDi daemon
# (iox-roudi) for Cyclone's shared memory on one host (docs/dds.md, "Shared memory on one host").
command -v node >/dev/null && command -v npm >/dev/null || packages+=(nodejs npm)
# The Python module and its tests and examples (python/, examples/python/).
packages+=(python3-dev pybind11-dev python3-numpy python3-pytest python3-matplotlib)

missing=()
for package in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "install-deps: installing ${missing[*]}"
  sudo=""
  [[ $(id -u) -eq 0 ]] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The report's JavaScript (the plotting library, the browser-test driver), pinned by package-lock.json.
stamp=report/node_modules/.package-lock.json
if [[ ! -f $stamp || report/package-lock.json -nt $stamp ]]; then
  echo "install-deps: npm ci in report/"
  npm ci --prefix report --no-audit --no-fund --loglevel=error
fi

# The independent reader of the MCAP recordings (@mcap/core, the ROS 2 message decoder), pinned the same way.
stamp=tests/record/node_modules/.package-lock.json
if [[ ! -f $stamp || tests/record/package-lock.json -nt $stamp ]]; then
  echo "install-deps: npm ci in tests/record/"
  npm ci --prefix tests/record --no-audit --no-fund --loglevel=error
fi
