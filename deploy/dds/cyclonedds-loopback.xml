<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS configuration for single-host runs (demo, tests, CI): every
     socket on the loopback interface, unicast discovery to 127.0.0.1, no
     multicast (the loopback device has no MULTICAST flag).  The domain id is
     not fixed here: each process takes it from PBD_DDS_DOMAIN (or dds.domain in
     its YAML config), so parallel test runs on different domains never see each
     other.  Use with CYCLONEDDS_URI=file://<path to this file>. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Unicast discovery needs predictable ports: every process takes the
           lowest free participant index and the peers below are probed for
           all of them. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
      <!-- A process that dies without a goodbye (SIGKILL) is forgotten
           after this, instead of Cyclone's default 10 s: until then a
           reliable keep-all writer (the sensor streams) keeps waiting for
           the dead reader's acknowledgements, which stalls the playback to
           the process that took its place. -->
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
  </Domain>
</CycloneDDS>
