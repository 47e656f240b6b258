<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profiles of the ankle rehabilitation robot (docs/dds.md).
  Participants:
    ankle_loopback  UDPv4 on 127.0.0.1 only, 127.0.0.1 as the initial peer, built-in transports
                    off: nothing leaves the machine. Every test uses it, and ankled uses it by
                    default on the simulated device.
    ankle_network   Fast DDS's default transports and discovery, for a hospital network.
    ankle_secure_loopback, ankle_secure_network
                    the same with DDS Security 1.1's builtin plugins (authentication PKI-DH,
                    access control Access-Permissions, cryptography AES-GCM-GMAC). They need a
                    role's security directory (scripts/dds-security-init.sh), whose files the
                    program adds and checks first; without one it refuses to start.
  Endpoints: one data_writer and one data_reader profile per topic, named after the topic.
  Instances: Fast DDS keeps at most 10 instances (keys) per endpoint unless told otherwise. The
  readers of a topic keyed by the robot alone that a clinic's records service reads from every
  robot (DeviceIdentity2, DeviceState, Heartbeat, OutboxRecord), and both ends of OutboxAck
  (the service writes one instance per robot, each robot hears all of them), keep as many as
  there are robots (max_instances 0: no bound, and so max_samples, which Fast DDS then asks; the
  history depth bounds each instance). With the default, an eleventh robot's samples
  were refused: measured, bench/README.md ("records").
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>ankle_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- On loopback a participant finds another only by probing its participant id, and
             ids go up with each participant on the host: with Fast DDS's default of 4, an
             ankled (re)started after five local subscribers and the fifth of them never meet.
             Cyclone's side (idl/cyclonedds_loopback.xml) probes as many. -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="ankle_loopback">
      <rtps>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>ankle_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="ankle_network">
      <rtps/>
    </participant>

    <participant profile_name="ankle_secure_loopback">
      <rtps>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>ankle_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>

    <participant profile_name="ankle_secure_network">
      <rtps>
        <propertiesPolicy>
          <properties>
            <property><name>dds.sec.auth.plugin</name><value>builtin.PKI-DH</value></property>
            <property><name>dds.sec.access.plugin</name><value>builtin.Access-Permissions</value></property>
            <property><name>dds.sec.crypto.plugin</name><value>builtin.AES-GCM-GMAC</value></property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>

    <!-- State-like topics: late joiners get the current value. -->
    <data_writer profile_name="ankle_rehab_DeviceIdentity">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_DeviceIdentity">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_DeviceIdentity2">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_DeviceIdentity2">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_DeviceState">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_DeviceState">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_SessionState">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <!-- A reader keeps every change it has not taken yet, so no transition is overwritten. -->
    <data_reader profile_name="ankle_rehab_SessionState">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- Telemetry: the newest matters, a lost batch is not resent. -->
    <data_writer profile_name="ankle_rehab_Telemetry">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_Telemetry">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos></topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- Reports and events: what hospitals log, kept for late joiners. -->
    <data_writer profile_name="ankle_rehab_RepetitionReport">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>512</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_RepetitionReport">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>512</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_SessionSummary">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_SessionSummary">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_Assessment">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_Assessment">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_StrengthReport">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_StrengthReport">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="ankle_rehab_SafetyEvent">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_SafetyEvent">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>256</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- Heartbeat: writing it asserts liveliness; a reader is told when 1.5 s pass without. -->
    <data_writer profile_name="ankle_rehab_Heartbeat">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>1</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_Heartbeat">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <liveliness>
          <kind>MANUAL_BY_TOPIC</kind>
          <lease_duration><sec>1</sec><nanosec>500000000</nanosec></lease_duration>
        </liveliness>
      </qos>
    </data_reader>
    <!-- The clinic's outbox (docs/clinic.md): what a reader misses comes again from the
         robot's outbox until it is acknowledged, so no durable history is kept here. -->
    <data_writer profile_name="ankle_rehab_OutboxRecord">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos></topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_OutboxRecord">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
    <data_writer profile_name="ankle_rehab_OutboxAck">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_OutboxAck">
      <topic><historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos><max_samples>0</max_samples><max_instances>0</max_instances></resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>
    <!-- One sample per clinic patient, every patient kept for a robot that joins later. -->
    <data_writer profile_name="ankle_rehab_ClinicPatient">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>100000</max_samples><max_instances>100000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_writer>
    <data_reader profile_name="ankle_rehab_ClinicPatient">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>100000</max_samples><max_instances>100000</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>
  </profiles>
</dds>
