<?xml version="1.0" encoding="UTF-8" ?>
<!--
  hil-fault-lab: Fast DDS on this machine only (Fast DDS 2.14, the ROS 2 Jazzy wheels).

  Applied by default by every entry point (hil_common.rosenv.ensure_loopback_discovery and
  scripts/env.sh) as FASTRTPS_DEFAULT_PROFILES_FILE together with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, unless the user set FASTRTPS_DEFAULT_PROFILES_FILE or
  FASTDDS_DEFAULT_PROFILES_FILE, another RMW_IMPLEMENTATION, or a range other than LOCALHOST.
  (rmw's own LOCALHOST range adds an any-address metatraffic locator, for which Fast DDS opens an
  unrestricted UDP transport on 0.0.0.0 and on every interface: hence SYSTEM_DEFAULT with this file,
  which does what LOCALHOST means itself.)

  - UDPv4 allowed only 127.0.0.1: every UDP socket, discovery and user data, listening and sending,
    is bound to the loopback address;
  - shared memory for data between processes of this host (no socket);
  - the built-in transports off;
  - discovery: no multicast (the unicast metatraffic locator is given), the initial peer is
    127.0.0.1 on the ports of participant ids 0..119 (maxInitialPeersRange; Fast DDS's default, 4,
    lets participants 5 and up miss each other: measured with 9 processes).

  To open it up (e.g. a DUT on another machine), set FASTRTPS_DEFAULT_PROFILES_FILE to a profile
  of your own (or ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET): see the README, "Network".
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hil_udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>120</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1" netmask_filter="OFF"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hil_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hil_loopback_participant" is_default_profile="true">
      <rtps>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>hil_udp_loopback</transport_id>
          <transport_id>hil_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- reliable repair within 50 ms (Fast DDS default: a heartbeat every 3 s): a sample dropped on the
         way to a CPU-starved recorder is resent while the writer's KEEP_LAST history (100 at 1 kHz:
         0.1 s of sim time) still holds it -->
    <data_writer profile_name="hil_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
