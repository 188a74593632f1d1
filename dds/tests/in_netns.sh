#!/bin/sh
# Runs a command in a network namespace of its own that looks like a host on a LAN: lo (127.0.0.1)
# and eth0 (192.0.2.2/24, multicast, the default route) whose other end (a veth peer in the same
# namespace) leads nowhere. What DDS sends there - Fast DDS's and Cyclone's multicast discovery
# included - is delivered on this "host" only and can never reach a real network, whatever
# interfaces the machine running the tests has. Exits 77 (the test is skipped) when no namespace can
# be made (needs root, or unprivileged user namespaces).
if [ "$1" != "--inside" ]; then
  unshare --net --map-root-user true 2>/dev/null || { echo "in_netns: cannot create a network namespace: skipped"; exit 77; }
  exec unshare --net --map-root-user "$0" --inside "$@"
fi
shift
set -e
ip link set lo up
ip link add eth0 type veth peer name eth1
ip link set eth1 up
ip addr add 192.0.2.2/24 dev eth0
ip link set eth0 up
ip route add default via 192.0.2.1 dev eth0
export FORMATION_IN_NETNS=1
exec "$@"
