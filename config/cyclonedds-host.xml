<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS for `formation launch` and `formation node` with `--network host`: seen by ROS 2 nodes
  with no configuration of their own, on this host and on the others of the network. The processes
  set CYCLONEDDS_URI to this file unless CYCLONEDDS_URI is already set, and add, after it, the
  host's default interface (an inline <NetworkInterface autodetermine="true" priority="default"/>)
  when the host has one besides lo (with lo only, the default interface is lo, which Cyclone refuses
  to select twice).

  - Participant discovery (SPDP) by multicast to 239.255.0.1, the address of the DDS specification
    that Fast DDS and Cyclone DDS use by default, on the default interface and on lo (multicast
    enabled on lo explicitly: Fast DDS with the Humble ROS_LOCALHOST_ONLY=1 whitelist sends its
    announcements there), and by unicast to 127.0.0.1, the initial peer of Jazzy's
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, which does not listen to multicast;
  - participant indices ("auto"), so that the unicast discovery ports are the ones RTPS computes
    (7400 + 250·domain + 10 + 2·index), where such a peer sends;
  - everything after discovery by unicast (AllowMulticast spdp): no data flooding the network.
  docs/dds.md, "Networks", says what each mode reaches.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" multicast="true"/>
      </Interfaces>
      <AllowMulticast>spdp</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <LeaseDuration>5 s</LeaseDuration>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
