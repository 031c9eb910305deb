<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for vehicles on one host with the servers (load tests, a
     gateway host): loopback, no multicast, and discovery of the servers only.
     A vehicle takes no participant index (random ports), so it occupies none
     of the indices the servers take (started first, with
     cyclone-loopback.xml: indices 0, 1, 2...), and probes only indices 0..9:
     vehicles never discover each other (the server's answer writers, one
     per vehicle participant, are still announced to every vehicle:
     docs/PERFORMANCE.md, "Participants").
     Up to 10 servers; the servers themselves use cyclone-loopback.xml.
     HeartbeatInterval 1 s (default 100 ms): a vehicle's one writer at 10 Hz
     otherwise heartbeats with nearly every sample and the server answers
     each with an ACKNACK; at 200 vehicle participants that was 1.47-1.51x
     the server's CPU per answer of one participant, 1.30-1.31x with 1 s. A
     lost sample is re-sent once the reader hears a heartbeat: up to ~1 s
     late instead of ~0.1 s (loopback loses none). -->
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
    <Internal>
      <HeartbeatInterval>1s</HeartbeatInterval>
    </Internal>
  </Domain>
</CycloneDDS>
