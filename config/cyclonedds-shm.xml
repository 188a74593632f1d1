<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS shared memory (iceoryx) for the processes of one host, added after the network mode's
  file: CYCLONEDDS_URI=file://$PWD/config/cyclonedds-loopback.xml,file://$PWD/config/cyclonedds-shm.xml
  with FORMATION_DDS_SHARED_MEMORY=1 and an iceoryx RouDi daemon running
  (iox-roudi -c config/iceoryx-roudi.toml). Samples between processes of this host then go through
  iceoryx's shared memory with a futex wake-up instead of a loopback UDP send and receive; discovery and
  every other host stay on UDP. docs/dds.md, "Shared memory on one host", says which readers and writers
  qualify and what it measured.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <SharedMemory>
      <Enable>true</Enable>
      <LogLevel>warn</LogLevel>
    </SharedMemory>
  </Domain>
</CycloneDDS>
