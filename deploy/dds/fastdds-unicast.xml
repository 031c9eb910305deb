<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS for networks without multicast: simple discovery by unicast to
     an explicit initial-peer list (interoperates with Cyclone participants
     using cyclone-unicast.xml; this is the setup for mixed-vendor fleets).
     Edit the peer addresses: a vehicle lists the servers, a server lists the
     other servers and, on small fleets, the vehicles' gateways. Fast DDS 2.9
     does not expand environment variables in XML: render this file per site
     (e.g. envsubst in an init container). The shipped peers are loopback so
     the tests load this exact file.
     Use: FASTRTPS_DEFAULT_PROFILES_FILE=/etc/terraloc/fastdds-unicast.xml -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_unicast</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="terraloc_unicast" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>udp_unicast</transport_id></userTransports>
      <builtin>
        <!-- No multicast discovery: announce and listen on unicast only. -->
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
