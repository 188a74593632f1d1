<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS for `formation launch` and `formation node` with `--network loopback` (the default):
  discovery to 127.0.0.1 only and no multicast, so the formation sends nothing to another host.
  The processes set CYCLONEDDS_URI to this file unless CYCLONEDDS_URI is already set; on a host
  that has a network interface besides lo they add, after this file, the host's default interface
  with multicast off (an inline <NetworkInterface autodetermine="true" multicast="false"/>): no
  discovery goes out there, but Cyclone may then send to this host's own address, which is what a
  ROS 2 node on Fast DDS's defaults announces; the kernel delivers that locally. (It is not in this
  file because on a host with lo only the default interface is lo, which Cyclone refuses to select
  twice.) docs/dds.md, "Networks", says what each mode reaches.

  Discovery is unicast: every participant takes the lowest free participant index ("auto"), binds
  the unicast ports of that index, and sends its SPDP announcements to the ports of indices
  0..MaxAutoParticipantIndex on 127.0.0.1. One index per process (each process has one participant),
  so this file has room for 100 processes per domain on one host: the world, a node per robot, test
  helpers and tools. Port numbers: 7400 + 250·domain + 10 + 2·index (+1), within the domain's 250
  ports. A ROS 2 process on rmw_cyclonedds on this host sees the formation with this file alone:
    CYCLONEDDS_URI=file://$PWD/config/cyclonedds-loopback.xml RMW_IMPLEMENTATION=rmw_cyclonedds_cpp \
      ROS_DOMAIN_ID=<domain> ros2 topic echo /leader/cmd_vel
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" priority="default"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <!-- A process that dies without saying goodbye (SIGKILL, a crash) is declared gone after this;
           the live ones renew their lease with every message and, when idle, on their own. -->
      <LeaseDuration>5 s</LeaseDuration>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
