<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of iiwa_rl: DDS traffic never leaves this host.

  * builtin transports off; only shared memory and UDPv4 bound to 127.0.0.1;
  * discovery by unicast to 127.0.0.1 only (no multicast on any interface);
  * used through FASTRTPS_DEFAULT_PROFILES_FILE together with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a fresh ROS_DOMAIN_ID per run
    (iiwa_rl_policy/dds.py sets all three).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>iiwa_rl_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>iiwa_rl_udp_loopback</transport_id>
        <type>UDPv4</type>
        <!-- unicast discovery probes this many participant ids on each initial peer:
             room for the three nodes, a trainer, a recorder, tools and tests -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="iiwa_rl_localhost" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>iiwa_rl_shm</transport_id>
          <transport_id>iiwa_rl_udp_loopback</transport_id>
        </userTransports>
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
      </rtps>
    </participant>
  </profiles>
</dds>
