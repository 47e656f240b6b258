<?xml version="1.0" encoding="UTF-8"?>
<!--
  Eclipse Cyclone DDS settings that talk to ankled's ankle_loopback Fast DDS profile
  (docs/dds.md, "Subscribing from another DDS vendor"): the loopback interface only, no
  multicast, 127.0.0.1 as the discovery peer, and a participant index of its own so that
  unicast discovery finds it on the port Fast DDS's initial peer list probes.
  Use: CYCLONEDDS_URI=file:///path/to/cyclonedds_loopback.xml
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
      <!-- As many participant ids as ankled's loopback profile probes (its maxInitialPeersRange):
           both sides of one host find each other however many participants run there. -->
      <MaxAutoParticipantIndex>31</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
