# A terraloc server and a simulated fleet on one Docker network.
#   docker compose -f deploy/docker/compose.yaml up --build
#   curl http://127.0.0.1:8642/api/sessions      # operator API of the server
# DDS discovery is unicast (no multicast needed): each container lists the
# other by its compose service name (deploy/dds/cyclone-unicast.xml).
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
