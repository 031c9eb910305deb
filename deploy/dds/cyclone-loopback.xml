<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS pinned to the loopback interface, no multicast (lo has none):
     discovery by unicast to 127.0.0.1 participant indices. Up to 101
     participants per domain on the host; each probes every index's port.
     Not more: index i listens on 7400 + 250 domain + 10..11 + 2 i, so an
     index above 119 lands in the next domain's ports, and probing there makes
     participants of two domains (two tests running at once) find each other.
     Larger fleets on one host: vehicles with cyclone-loopback-vehicle.xml. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>100</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
