# syntax=docker/dockerfile:1
# terraloc image: terraloc-server and the terraloc CLI (fleet simulator,
# operator tools). Multi-stage: the build stage has the toolchain and -dev
# packages; the runtime stage only the shared libraries the two binaries
# link (checked against `readelf -d` of the built binaries by
# tests/integration/deploy_check.sh) and runs as an unprivileged user.
#   docker build -f deploy/docker/Dockerfile -t terraloc .
#   docker run --rm -p 8642:8642 terraloc            # server, builtin map
#   docker compose -f deploy/docker/compose.yaml up  # server + simulated fleet

FROM debian:12 AS build
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      build-essential cmake ninja-build pkg-config \
      libeigen3-dev libcli11-dev libspdlog-dev libfmt-dev nlohmann-json3-dev \
      libsqlite3-dev libgeographiclib-dev libcpp-httplib-dev libyaml-cpp-dev libsystemd-dev \
      cyclonedds-dev libfastrtps-dev libfastcdr-dev fastddsgen \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY cmake cmake
COPY common common
COPY idl idl
COPY server server
COPY client client
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DTERRALOC_BUILD_TESTS=OFF -DTERRALOC_BUILD_BENCH=OFF \
 && cmake --build /build -j"$(nproc)" --target terraloc-server terraloc \
 && install -D -m 0755 /build/bin/terraloc-server /out/usr/bin/terraloc-server \
 && install -D -m 0755 /build/bin/terraloc /out/usr/bin/terraloc \
 && find /build -name 'libterraloc*.so*' -exec cp -a {} /out/usr/lib/ \;

FROM debian:12-slim AS runtime
# Runtime libraries only (keep in step with the NEEDED entries; the test
# above fails when a linked library's package is missing here).
RUN apt-get update \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends \
      libddsc0debian libfastrtps2.9 libfastcdr1 \
      libcpp-httplib0.11 libspdlog1.10 libfmt9 libgeographiclib23 \
      libsqlite3-0 libyaml-cpp0.7 libsystemd0 libssl3 libstdc++6 \
      ca-certificates curl \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 999 --user-group --home-dir /var/lib/terraloc --create-home --shell /usr/sbin/nologin terraloc
COPY --from=build /out/ /
RUN ldconfig
COPY deploy/config/terraloc-server.yaml /etc/terraloc/terraloc-server.yaml
COPY deploy/dds/*.xml /etc/terraloc/
ENV CYCLONEDDS_URI=file:///etc/terraloc/cyclone-unicast.xml \
    FASTRTPS_DEFAULT_PROFILES_FILE=/etc/terraloc/fastdds-unicast.xml
USER terraloc
WORKDIR /var/lib/terraloc
EXPOSE 8642/tcp
# DDS uses UDP 7400 + 250 * domain + ... (docs/OPERATIONS.md).
HEALTHCHECK --interval=10s --timeout=3s --start-period=20s \
  CMD curl -fsS http://127.0.0.1:8642/healthz || exit 1
ENTRYPOINT ["/usr/bin/terraloc-server"]
CMD ["--config", "/etc/terraloc/terraloc-server.yaml"]
