<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for networks without multicast (cloud VPCs, Kubernetes pod
     networks, most WANs): discovery by unicast to an explicit peer list.
     Works with Fast DDS participants using fastdds-unicast.xml (mixed-vendor
     fleets use this simple discovery; Cyclone cannot use the Fast DDS
     discovery server).
     Environment (expanded by Cyclone when the file is loaded):
       TERRALOC_DDS_INTERFACE  interface name or address to use (default: auto)
       TERRALOC_DDS_PEER_1..3  peer hosts: the servers' addresses / DNS names;
                               a vehicle lists the servers, a server lists the
                               other servers (unset peers default to 127.0.0.1)
     Use: CYCLONEDDS_URI=file:///etc/terraloc/cyclone-unicast.xml -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface autodetermine="${TERRALOC_DDS_AUTODETERMINE:-true}" name="${TERRALOC_DDS_INTERFACE:-}"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Unicast discovery probes ports of participant indices 0..N per peer. -->
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="${TERRALOC_DDS_PEER_1:-127.0.0.1}"/>
        <Peer address="${TERRALOC_DDS_PEER_2:-127.0.0.1}"/>
        <Peer address="${TERRALOC_DDS_PEER_3:-127.0.0.1}"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
