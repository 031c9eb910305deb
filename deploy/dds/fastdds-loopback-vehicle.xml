<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS for vehicles on one host with ONE server (load tests with one
     participant per vehicle): loopback UDPv4 as fastdds-loopback.xml, but a
     vehicle sends its participant announcements to participant id 0 only
     (the server, started first): vehicles never discover each other, so
     discovery traffic grows with the vehicles, not with their square
     (docs/PERFORMANCE.md, "Participants"). With the default (ids 0..3) the
     vehicles that took ids 1..3 receive every other vehicle's announcements.
     A participant takes the first free id; mutation_tries lets the 101st and
     later participants on the host find one (the default, 100 tries, fails
     them: "no terraloc-server matched"). Ids above 119 use the ports of the
     next domain: keep that one free. Several servers on the host (sharded,
     hot standby): fastdds-loopback.xml. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <sendBufferSize>4194304</sendBufferSize>
      <receiveBufferSize>4194304</receiveBufferSize>
      <maxInitialPeersRange>1</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="terraloc_loopback_vehicle" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>udp_loopback</transport_id></userTransports>
      <builtin>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <mutation_tries>1000</mutation_tries>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
