# A terraloc server and a simulated fleet on one Docker network.
#   docker compose -f deploy/docker/compose.yaml up --build
#   curl http://127.0.0.1:8642/api/sessions      # operator API of the server
# DDS discovery is unicast (no multicast needed): each container lists the
# other by its compose service name (deploy/dds/cyclone-unicast.xml).
# Sharded instead (profile `sharded`: one etcd as the region registry, three
# servers owning a region each and backing up the next, a fleet across them):
#   docker compose -f deploy/docker/compose.yaml --profile sharded up --build etcd shard-0 shard-1 shard-2 fleet-sharded
name: terraloc
services:
  server:
    build:
      context: ../..
      dockerfile: deploy/docker/Dockerfile
    image: terraloc:latest
    command: ["--config", "/etc/terraloc/terraloc-server.yaml", "--server-id", "compose-server"]
    environment:
      TERRALOC_DDS_PEER_1: server
      TERRALOC_DDS_PEER_2: fleet
    ports:
      - "127.0.0.1:8642:8642"
    restart: on-failure
  fleet:
    image: terraloc:latest
    depends_on:
      server:
        condition: service_healthy
    entrypoint: ["/usr/bin/terraloc"]
    command: ["sim", "--vehicles", "8", "--sensor", "HG1700,Landmark30", "--duration", "3600", "--json"]
    environment:
      TERRALOC_DDS_PEER_1: server
      TERRALOC_DDS_PEER_2: fleet
    healthcheck:
      disable: true
  # --- profile sharded -------------------------------------------------------
  etcd:
    profiles: ["sharded"]
    image: quay.io/coreos/etcd:v3.4.23
    command:
      - /usr/local/bin/etcd
      - --name=etcd
      - --data-dir=/etcd-data
      - --listen-client-urls=http://0.0.0.0:2379
      - --advertise-client-urls=http://etcd:2379
    healthcheck:
      test: ["CMD", "/usr/local/bin/etcdctl", "endpoint", "health"]
      interval: 2s
      retries: 15
  shard-0: &shard
    profiles: ["sharded"]
    image: terraloc:latest
    depends_on:
      etcd:
        condition: service_healthy
    command: ["--config", "/etc/terraloc/terraloc-server.yaml", "--server-id", "shard-0", "--regions", "3",
              "--own", "0", "--backup", "1", "--coordinator", "http://etcd:2379"]
    # Every container lists the three servers; the fleet is learnt from its
    # own announcements to them.
    environment: &shard-peers
      TERRALOC_DDS_PEER_1: shard-0
      TERRALOC_DDS_PEER_2: shard-1
      TERRALOC_DDS_PEER_3: shard-2
    ports:
      - "127.0.0.1:8650:8642"
    restart: on-failure
  shard-1:
    <<: *shard
    command: ["--config", "/etc/terraloc/terraloc-server.yaml", "--server-id", "shard-1", "--regions", "3",
              "--own", "1", "--backup", "2", "--coordinator", "http://etcd:2379"]
    ports:
      - "127.0.0.1:8651:8642"
  shard-2:
    <<: *shard
    command: ["--config", "/etc/terraloc/terraloc-server.yaml", "--server-id", "shard-2", "--regions", "3",
              "--own", "2", "--backup", "0", "--coordinator", "http://etcd:2379"]
    ports:
      - "127.0.0.1:8652:8642"
  fleet-sharded:
    profiles: ["sharded"]
    image: terraloc:latest
    depends_on:
      shard-0:
        condition: service_healthy
    entrypoint: ["/usr/bin/terraloc"]
    command: ["sim", "--vehicles", "12", "--regions", "3", "--duration", "3600", "--json"]
    environment: *shard-peers
    healthcheck:
      disable: true
