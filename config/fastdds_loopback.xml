<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile that keeps all DDS traffic on this host (iiwa_rl; docs/ros.md).

  - builtin transports off; only shared memory and UDPv4 bound to 127.0.0.1;
  - discovery by unicast to 127.0.0.1 (initial peers), no multicast locators;
  - maxInitialPeersRange 32: up to 32 participants per domain find each other
    (Fast DDS's default of 4 is too few for sim + policy + curriculum + recorder + tools).

  Loaded through FASTRTPS_DEFAULT_PROFILES_FILE (see iiwa_rl_sim/ros/dds.py), together with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a fresh ROS_DOMAIN_ID per run.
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
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="iiwa_rl_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>iiwa_rl_shm</transport_id>
          <transport_id>iiwa_rl_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
