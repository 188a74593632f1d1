<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS for a formation run on one machine: discovery and data over the loopback interface only,
  so nothing leaves the host and no firewall or network is needed. `formation launch` sets
  CYCLONEDDS_URI to this file unless CYCLONEDDS_URI is already set.

  Loopback has no multicast, so discovery is unicast: every participant takes the lowest free
  participant index ("auto"), binds the unicast ports of that index, and sends its SPDP announcements
  to the ports of indices 0..MaxAutoParticipantIndex on 127.0.0.1. One index per process (each process
  has one participant), so this file has room for 100 processes per domain on one host: the world,
  a node per robot, test helpers and tools (ddsperf, ros2 topic echo with rmw_cyclonedds, which uses
  the same rules). Port numbers: 7400 + 250·domain + 10 + 2·index (+1), within the domain's 250 ports.
  A ROS 2 process that should see the formation uses the same file:
    CYCLONEDDS_URI=file://$PWD/config/cyclonedds-loopback.xml RMW_IMPLEMENTATION=rmw_cyclonedds_cpp \
      ROS_DOMAIN_ID=<domain> ros2 topic echo /leader/cmd_vel
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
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
