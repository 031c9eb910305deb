<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for vehicles on one host with the servers (load tests, a
     gateway host): loopback, no multicast, and discovery of the servers only.
     A vehicle takes no participant index (random ports), so it occupies none
     of the indices the servers take (started first, with
     cyclone-loopback.xml: indices 0, 1, 2...), and probes only indices 0..9:
     vehicles never discover each other, discovery traffic grows with the
     vehicles, not with their square (docs/PERFORMANCE.md, "Participants").
     Up to 10 servers; the servers themselves use cyclone-loopback.xml. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface name="lo"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>none</ParticipantIndex>
      <MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>
      <Peers><Peer address="127.0.0.1"/></Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
