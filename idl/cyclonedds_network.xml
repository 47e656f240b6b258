<?xml version="1.0" encoding="UTF-8"?>
<!--
  Eclipse Cyclone DDS settings that talk to ankled's ankle_network Fast DDS profile (docs/dds.md):
  SPDP multicast discovery, as Fast DDS's defaults do. Name the interface of the device network
  (here "lo", the only one in the tests' private network namespace).
  Use: CYCLONEDDS_URI=file:///path/to/cyclonedds_network.xml
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo" multicast="true"/>
      </Interfaces>
      <AllowMulticast>true</AllowMulticast>
    </General>
  </Domain>
</CycloneDDS>
