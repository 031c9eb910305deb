<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS discovery-server setup for Fast-DDS-only fleets: every server,
     vehicle and operator tool is a CLIENT of one (or more) discovery servers
     instead of discovering every participant by itself. Start the server with
       fast-discovery-server -i 0 -l <address> -p 11811
     (server id 0 has the GUID prefix below). A Cyclone DDS participant cannot
     use the Fast DDS discovery server, and discovery-server clients are not
     seen by Cyclone's simple discovery: mixed-vendor fleets use
     cyclone-unicast.xml / fastdds-unicast.xml instead.
     Use: FASTRTPS_DEFAULT_PROFILES_FILE=/etc/terraloc/fastdds-discovery-client.xml -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_ds</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="terraloc_discovery_client" is_default_profile="true">
    <rtps>
      <useBuiltinTransports>false</useBuiltinTransports>
      <userTransports><transport_id>udp_ds</transport_id></userTransports>
      <builtin>
        <discovery_config>
          <discoveryProtocol>CLIENT</discoveryProtocol>
          <discoveryServersList>
            <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
              <metatrafficUnicastLocatorList>
                <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
              </metatrafficUnicastLocatorList>
            </RemoteServer>
          </discoveryServersList>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
