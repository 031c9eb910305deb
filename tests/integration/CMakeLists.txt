# Multi-process loopback runs: terraloc-server + a fleet through the client
# library, for every server/client vendor pairing. Each test has its own DDS
# domain so ctest -j2 can run them side by side; DDS is pinned to 127.0.0.1.
# The checks' shared harness: child servers, bounded waits, the operator
# endpoint's JSON, the offline tracker's answers.
add_library(terraloc_test_harness STATIC harness/harness.cpp)
target_include_directories(terraloc_test_harness PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terraloc_test_harness PUBLIC terraloc::client terraloc::common nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::HTTPLIB)

add_executable(terraloc_loopback_check loopback_check.cpp)
target_link_libraries(terraloc_loopback_check PRIVATE terraloc_test_harness terraloc::client terraloc::common CLI11::CLI11)
add_dependencies(terraloc_loopback_check terraloc-server)

set(LOOPBACK_ENV
  "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/dds/cyclone-loopback.xml"
  "FASTRTPS_DEFAULT_PROFILES_FILE=${PROJECT_SOURCE_DIR}/deploy/dds/fastdds-loopback.xml")
set(domain 61)
foreach(pair "cyclone;cyclone" "fastdds;fastdds" "cyclone;fastdds" "fastdds;cyclone")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  add_test(NAME loopback.${srv}_server.${cli}_clients
    COMMAND terraloc_loopback_check --server-bin $<TARGET_FILE:terraloc-server>
            --server-dds ${srv} --client-dds ${cli} --domain ${domain} --vehicles 50 --samples 300
            --server-log ${CMAKE_CURRENT_BINARY_DIR}/server-${srv}-${cli}.log)
  set_tests_properties(loopback.${srv}_server.${cli}_clients PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS integration)
  math(EXPR domain "${domain} + 1")
endforeach()

# Fleet batches (--batch), every vendor pairing (domains 220-223): each vehicle
# drives per vehicle and, as a twin, through a batching connection; both fully
# answered, equal to the offline tracker and to each other.
set(domain 220)
foreach(pair "cyclone;cyclone" "fastdds;fastdds" "cyclone;fastdds" "fastdds;cyclone")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  add_test(NAME loopback.batch.${srv}_server.${cli}_clients
    COMMAND terraloc_loopback_check --server-bin $<TARGET_FILE:terraloc-server> --batch
            --server-dds ${srv} --client-dds ${cli} --domain ${domain} --vehicles 20 --samples 300
            --server-log ${CMAKE_CURRENT_BINARY_DIR}/server-batch-${srv}-${cli}.log)
  set_tests_properties(loopback.batch.${srv}_server.${cli}_clients PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS integration)
  math(EXPR domain "${domain} + 1")
endforeach()

# Fleet batches through both vendors' server transports in one process
# (domains 224/225): tagged samples, malformed batches counted and reported.
add_executable(terraloc_batch_transport_tests batch_transport_test.cpp)
target_link_libraries(terraloc_batch_transport_tests PRIVATE terraloc_wire terraloc_idl_cyclone GTest::gtest_main)
foreach(vendor cyclone fastdds)  # add_test: both environment entries (gtest_discover_tests flattens the list)
  add_test(NAME loopback.batch_transport.${vendor}
    COMMAND terraloc_batch_transport_tests --gtest_filter=*/${vendor})  # both tests of that server vendor
  set_tests_properties(loopback.batch_transport.${vendor} PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 60 LABELS integration)
endforeach()

# Answer routing's fallback for a client that does not route (domains 212, 213).
add_executable(terraloc_route_fallback_tests route_fallback_test.cpp)
target_link_libraries(terraloc_route_fallback_tests PRIVATE terraloc_wire GTest::gtest_main)
foreach(vendor cyclone fastdds)
  add_test(NAME loopback.route_fallback.${vendor}
    COMMAND terraloc_route_fallback_tests --gtest_filter=*/${vendor})
  set_tests_properties(loopback.route_fallback.${vendor} PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS integration)
endforeach()

# Cyclone write batching on server and clients (domain 59).
add_test(NAME loopback.cyclone_write_batch
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/batch_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          59 ${CMAKE_CURRENT_BINARY_DIR}/write-batch)
set_tests_properties(loopback.cyclone_write_batch PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120
  LABELS integration)

add_test(NAME common_has_no_dds COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_common_no_dds.sh ${PROJECT_SOURCE_DIR})

# The installed package: find_package(terraloc) + terraloc::client from outside.
add_test(NAME client_package_find_package
  COMMAND sh ${PROJECT_SOURCE_DIR}/tests/package/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} $<BOOL:${TERRALOC_SANITIZE}>)
set_tests_properties(client_package_find_package PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/dds/cyclone-loopback.xml" TIMEOUT 180)

# Operator HTTP endpoint with a small fleet, both vendors (ports 18761/18762).
set(port 18761)
foreach(v cyclone fastdds)
  add_test(NAME ops.http_endpoints.${v}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ops_http_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            ${v} ${domain} ${port} ${CMAKE_CURRENT_BINARY_DIR}/ops-http-${v})
  set_tests_properties(ops.http_endpoints.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 90 LABELS integration)
  math(EXPR domain "${domain} + 1")
  math(EXPR port "${port} + 1")
endforeach()

# Operator HTTP under 64/200 idle connections and beyond its connection limit,
# both vendors (domains 228/229, ports 18763/18764).
set(port 18763)
set(idle_domain 228)
foreach(v cyclone fastdds)
  add_test(NAME ops.http_idle_connections.${v}
    COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/ops_http_idle_check.py $<TARGET_FILE:terraloc-server>
            ${v} ${idle_domain} ${port} ${CMAKE_CURRENT_BINARY_DIR}/ops-http-idle-${v})
  set_tests_properties(ops.http_idle_connections.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120
    LABELS integration)
  math(EXPR idle_domain "${idle_domain} + 1")
  math(EXPR port "${port} + 1")
endforeach()

# terraloc ctl over DDS (session status + commands), both vendors (ports 18771/18772).
set(port 18771)
foreach(v cyclone fastdds)
  add_test(NAME ops.ctl.${v}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ops_ctl_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            ${v} ${domain} ${port} ${CMAKE_CURRENT_BINARY_DIR}/ops-ctl-${v})
  set_tests_properties(ops.ctl.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS integration)
  math(EXPR domain "${domain} + 1")
  math(EXPR port "${port} + 1")
endforeach()

# ctl across vendors: Fast DDS server, Cyclone ctl and the reverse (ports 18773/18774).
add_test(NAME ops.ctl.fastdds_server.cyclone_ctl
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ops_ctl_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          fastdds ${domain} 18773 ${CMAKE_CURRENT_BINARY_DIR}/ops-ctl-fastdds-cyclone cyclone)
math(EXPR domain "${domain} + 1")
add_test(NAME ops.ctl.cyclone_server.fastdds_ctl
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ops_ctl_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          cyclone ${domain} 18774 ${CMAKE_CURRENT_BINARY_DIR}/ops-ctl-cyclone-fastdds fastdds)
math(EXPR domain "${domain} + 1")
set_tests_properties(ops.ctl.fastdds_server.cyclone_ctl ops.ctl.cyclone_server.fastdds_ctl PROPERTIES
  ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS integration)

# Dashboard in headless Chromium (skipped, exit 77, when chromium is absent).
add_test(NAME ops.dashboard_chromium
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/ops_dashboard_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          cyclone ${domain} 18781 ${CMAKE_CURRENT_BINARY_DIR}/ops-dashboard)
set_tests_properties(ops.dashboard_chromium PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150
  SKIP_RETURN_CODE 77 LABELS integration)
math(EXPR domain "${domain} + 1")

# deploy/: lint, systemd-analyze verify, the deployed config, manifests vs
# config, Dockerfile runtime packages; sd_notify readiness; and every DDS
# configuration file of deploy/dds loaded by the real libraries
# (domains 160-165, ports 18860-18865).
add_test(NAME deploy.files
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/deploy_check.sh ${PROJECT_SOURCE_DIR}
          $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc> ${CMAKE_CURRENT_BINARY_DIR}/deploy-files
          $<BOOL:${TERRALOC_SANITIZE}>)
set_tests_properties(deploy.files PROPERTIES TIMEOUT 60 LABELS deploy)
add_test(NAME deploy.sd_notify
  COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/sd_notify_check.py $<TARGET_FILE:terraloc-server>
          ${PROJECT_SOURCE_DIR}/deploy/config/terraloc-server.yaml 160 18860 ${CMAKE_CURRENT_BINARY_DIR}/deploy-notify)
set_tests_properties(deploy.sd_notify PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 60 LABELS "deploy;integration")
set(domain 161)
set(port 18861)
foreach(mode cyclone-unicast fastdds-unicast mixed-unicast discovery-server loopback-vehicle)
  add_test(NAME deploy.dds.${mode}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/deploy_dds_check.sh ${mode} ${PROJECT_SOURCE_DIR}
            $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc> ${domain} ${port}
            ${CMAKE_CURRENT_BINARY_DIR}/deploy-dds-${mode})
  set_tests_properties(deploy.dds.${mode} PROPERTIES TIMEOUT 120 LABELS "deploy;integration")
  math(EXPR domain "${domain} + 1")
  math(EXPR port "${port} + 1")
endforeach()

# DDS Security (domains 140-145, ports 18840-18845): secured tracking and
# intruders kept out for three vendor pairings; encryption seen on the wire
# by a raw-socket loopback capture (skipped, exit 77, without CAP_NET_RAW).
add_executable(terraloc_intruder intruder.cpp)
target_link_libraries(terraloc_intruder PRIVATE terraloc_wire CLI11::CLI11)
add_executable(terraloc_udp_capture udp_capture.cpp)
target_link_libraries(terraloc_udp_capture PRIVATE CLI11::CLI11)
set(SECURITY_INIT ${PROJECT_SOURCE_DIR}/scripts/security-init)
set(sec_domain 140)
set(sec_port 18840)
foreach(pair "cyclone;cyclone" "fastdds;fastdds" "fastdds;cyclone")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  add_test(NAME security.${srv}_server.${cli}_clients
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/security_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            $<TARGET_FILE:terraloc_intruder> ${SECURITY_INIT} ${srv} ${cli} ${sec_domain} ${sec_port}
            ${CMAKE_CURRENT_BINARY_DIR}/security-${srv}-${cli})
  set_tests_properties(security.${srv}_server.${cli}_clients PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS "integration;security")
  math(EXPR sec_domain "${sec_domain} + 1")
  math(EXPR sec_port "${sec_port} + 1")
endforeach()
# Cyclone server with Fast DDS clients: only when the Cyclone side starts the
# PKI-DH handshake, i.e. has the lower GUID prefix, which PKI-DH derives from the
# certificate subject. "server-41" sorts below "vehicle" and "operator" (0x89 <
# 0x91, 0xb5; scripts/security-init prints them); "server" (0xc6) does not.
add_test(NAME security.cyclone_server.fastdds_clients
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/security_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          $<TARGET_FILE:terraloc_intruder> ${SECURITY_INIT} cyclone fastdds 145 18845
          ${CMAKE_CURRENT_BINARY_DIR}/security-cyclone-fastdds server-41)
set_tests_properties(security.cyclone_server.fastdds_clients PROPERTIES
  ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS "integration;security")
foreach(v cyclone fastdds)
  add_test(NAME security.capture_encrypted.${v}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/security_capture_check.sh $<TARGET_FILE:terraloc-server>
            $<TARGET_FILE:terraloc> $<TARGET_FILE:terraloc_udp_capture> $<TARGET_FILE:terraloc_intruder>
            ${SECURITY_INIT} ${v} ${sec_domain} ${sec_port} ${CMAKE_CURRENT_BINARY_DIR}/security-capture-${v})
  set_tests_properties(security.capture_encrypted.${v} PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150 SKIP_RETURN_CODE 77 LABELS "integration;security")
  math(EXPR sec_domain "${sec_domain} + 1")
  math(EXPR sec_port "${sec_port} + 1")
endforeach()

# Hot standby: primary + standby servers, a 20-vehicle fleet at 100 Hz, the
# primary killed (SIGKILL) or stopped (SIGTERM) 3 s into an 8 s stream.
# Domains 130-135; HTTP ports 18830-18839 (primary, standby, restarted
# primary); tests sharing ports hold the same RESOURCE_LOCK.
add_executable(terraloc_failover_check failover_check.cpp)
target_link_libraries(terraloc_failover_check PRIVATE terraloc_test_harness terraloc::client terraloc::common CLI11::CLI11
  nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
add_dependencies(terraloc_failover_check terraloc-server)
set(ha_domain 130)
# The takeover gap is ~1.1 s (heartbeats missed for takeover_after_s, then the
# replay); the sanitized build runs ~3x slower and its gaps reached 1.6-1.7 s
# with a 1.5 s bound (the p50 stayed ~1.1 s): the bound is 2.5 s there.
if(TERRALOC_SANITIZE)
  set(ha_gap_bound 2.5)
else()
  set(ha_gap_bound 1.5)
endif()
# server vendor; client vendor; mode; HTTP port; restart the primary at 5 s
foreach(spec "cyclone;fastdds;kill;18830;1" "fastdds;cyclone;kill;18833;1" "cyclone;cyclone;kill;18836;0"
             "fastdds;fastdds;kill;18838;0" "cyclone;cyclone;term;18836;0" "fastdds;fastdds;term;18838;0")
  list(GET spec 0 srv)
  list(GET spec 1 cli)
  list(GET spec 2 mode)
  list(GET spec 3 port)
  list(GET spec 4 restart)
  set(extra)
  if(restart)
    set(extra --restart-primary-at 5)
  endif()
  set(name failover.${srv}_servers.${cli}_clients.${mode})
  add_test(NAME ${name}
    COMMAND terraloc_failover_check --server-bin $<TARGET_FILE:terraloc-server>
            --server-dds ${srv} --client-dds ${cli} --mode ${mode} --domain ${ha_domain} --port ${port}
            --vehicles 20 --rate 100 --seconds 8 --stop-at 3 --gap-bound ${ha_gap_bound} ${extra}
            --log-prefix ${CMAKE_CURRENT_BINARY_DIR}/failover-${srv}-${cli}-${mode})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150
    LABELS "integration;failover" RESOURCE_LOCK failover_port_${port})
  math(EXPR ha_domain "${ha_domain} + 1")
endforeach()

# Hot standby with fleet batches (domain 226, ports 19050-19052): the standby
# replays muted answers as EstimateBatches; Fast DDS servers to Cyclone clients
# is the pairing that lost whole replayed batches when they were 1024 long.
add_test(NAME loopback.batch_failover.fastdds_servers.cyclone_clients
  COMMAND terraloc_failover_check --server-bin $<TARGET_FILE:terraloc-server> --batch --max-missing 0
          --server-dds fastdds --client-dds cyclone --mode kill --domain 226 --port 19050
          --vehicles 20 --rate 100 --seconds 8 --stop-at 3 --gap-bound ${ha_gap_bound}
          --log-prefix ${CMAKE_CURRENT_BINARY_DIR}/batch-failover-fastdds-cyclone)
set_tests_properties(loopback.batch_failover.fastdds_servers.cyclone_clients PROPERTIES
  ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150 LABELS "integration;failover")

# Bad input (docs/RELIABILITY.md): every case on its own vehicle while a
# reference vehicle is compared with the offline tracker; server of each
# vendor, clients on the same and on the other vendor. Domains 100-103, ports 18800-18803.
add_executable(terraloc_bad_input_check bad_input_check.cpp)
target_link_libraries(terraloc_bad_input_check PRIVATE terraloc_test_harness terraloc::client terraloc_wire terraloc::common CLI11::CLI11
  PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(terraloc_bad_input_check terraloc-server)
set(bad_domain 100)
set(bad_port 18800)
foreach(pair "cyclone;cyclone" "fastdds;fastdds" "cyclone;fastdds" "fastdds;cyclone")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  add_test(NAME reliability.bad_input.${srv}_server.${cli}_clients
    COMMAND terraloc_bad_input_check --server-bin $<TARGET_FILE:terraloc-server>
            --server-dds ${srv} --client-dds ${cli} --domain ${bad_domain} --http-port ${bad_port}
            --server-log ${CMAKE_CURRENT_BINARY_DIR}/bad-input-${srv}-${cli}.log)
  set_tests_properties(reliability.bad_input.${srv}_server.${cli}_clients PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS "integration;reliability")
  math(EXPR bad_domain "${bad_domain} + 1")
  math(EXPR bad_port "${bad_port} + 1")
endforeach()

# Session cap: a second fleet past sessions.max_sessions 6 (domains 230-231, ports 19080-19081).
set(cap_domain 230)
set(cap_port 19080)
foreach(v cyclone fastdds)
  add_test(NAME reliability.session_cap.${v}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/session_cap_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            ${v} ${cap_domain} ${cap_port} ${CMAKE_CURRENT_BINARY_DIR}/session-cap-${v})
  set_tests_properties(reliability.session_cap.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 180
    LABELS "integration;reliability")
  math(EXPR cap_domain "${cap_domain} + 1")
  math(EXPR cap_port "${cap_port} + 1")
endforeach()

# A bad map or configuration file stops terraloc-server at start with a message
# naming the file and the problem (no DDS traffic: it exits before the transport starts).
foreach(v cyclone fastdds)
  add_test(NAME reliability.bad_startup.${v}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bad_startup_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            ${v} ${CMAKE_CURRENT_BINARY_DIR}/bad-startup-${v})
  set_tests_properties(reliability.bad_startup.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120
    LABELS "integration;reliability")
endforeach()

# Scale-out: three sharded servers (2 Cyclone + 1 Fast DDS), region keys in a
# throwaway etcd per test (ports PORT+5000, PORT+5100), 12 vehicles crossing
# region borders; hand-overs (Cyclone clients) and takeover after kill -9 of
# the Cyclone region-1 server (Fast DDS clients) or of the Fast DDS region-2
# server (Cyclone clients); the killed one restarted gets its region handed
# back (rejoin). Domains 170-173, ports 18870-18872, 18880-18882,
# 18885-18887, 18890-18892.
# Fencing: srv-r2 (Fast DDS) stopped for twice the lease and continued (Fast
# DDS clients, domain 174, ports 18895-18897); the registry killed for longer
# than the lease and restarted (Cyclone clients, domain 175, ports 18900-18902).
# Each row: test name, client vendor, domain, port base, mode, output directory.
foreach(row
    "handover;cyclone;170;18870;handover;scale-handover"
    "takeover;fastdds;171;18880;takeover-r1;scale-takeover"
    "takeover_fastdds_server;cyclone;172;18885;takeover-r2;scale-takeover-fastdds"
    "rejoin;fastdds;173;18890;rejoin-r1;scale-rejoin"
    "stall;fastdds;174;18895;stall-r2;scale-stall"
    "etcd_stop;cyclone;175;18900;etcd-stop;scale-etcd-stop")
  list(GET row 0 name)
  list(GET row 1 cdds)
  list(GET row 2 dom)
  list(GET row 3 port)
  list(GET row 4 mode)
  list(GET row 5 dir)
  add_test(NAME scale.${name}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scale_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
            ${cdds} ${dom} ${port} ${mode} ${CMAKE_CURRENT_BINARY_DIR}/${dir})
  set_tests_properties(scale.${name} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150 LABELS "integration;scale")
endforeach()
# The same hand-over run with fleet batches (servers --batch, sim --batch;
# domain 227, ports 19053-19055): every sample answered once across the shards.
add_test(NAME loopback.batch_scale.handover
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/scale_check.sh $<TARGET_FILE:terraloc-server> $<TARGET_FILE:terraloc>
          cyclone 227 19053 handover ${CMAKE_CURRENT_BINARY_DIR}/batch-scale-handover)
set_tests_properties(loopback.batch_scale.handover PROPERTIES
  ENVIRONMENT "${LOOPBACK_ENV};BATCH=1" TIMEOUT 150 LABELS "integration;scale")

# Idle vehicles release their estimate instances (sessions.estimate_release_s
# 0.5 s; Cyclone servers unregister them, at least 2 per vehicle): 20
# vehicles stream 150 samples, fall silent for 2 s, stream 150 more; every
# answer arrives once, in order, equal to the offline tracker, on every
# vendor pairing (domains 206-209).
set(idle_domain 206)
foreach(pair "cyclone;cyclone" "cyclone;fastdds" "fastdds;cyclone" "fastdds;fastdds")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  add_test(NAME reliability.idle_release.${srv}_server.${cli}_clients
    COMMAND terraloc_loopback_check --server-bin $<TARGET_FILE:terraloc-server>
            --server-dds ${srv} --client-dds ${cli} --domain ${idle_domain} --vehicles 20 --samples 300
            --pause-after 150 --pause-s 2
            --server-log ${CMAKE_CURRENT_BINARY_DIR}/idle-release-${srv}-${cli}.log)
  set_tests_properties(reliability.idle_release.${srv}_server.${cli}_clients PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV};TL_SERVER_CONFIG=${CMAKE_CURRENT_SOURCE_DIR}/idle_release.json"
    TIMEOUT 120 LABELS "integration;reliability")
  math(EXPR idle_domain "${idle_domain} + 1")
endforeach()

# A client process killed -9 does not disturb the other vehicles (domains
# 124-125, ports 18824-18825).
set(kdomain 124)
foreach(vendor cyclone fastdds)
  math(EXPR kport "18700 + ${kdomain}")
  add_test(NAME reliability.client_kill.${vendor}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/client_kill_check.sh $<TARGET_FILE:terraloc-server>
            $<TARGET_FILE:terraloc> ${vendor} ${kdomain} ${kport} ${CMAKE_CURRENT_BINARY_DIR}/client-kill-${vendor})
  set_tests_properties(reliability.client_kill.${vendor} PROPERTIES
    ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 120 LABELS "integration;reliability")
  math(EXPR kdomain "${kdomain} + 1")
endforeach()

# Crash and restart: kill -9 the server mid-run, restart it on its state
# database, the fleet keeps streaming; server/fleet vendor pairings (domains
# 120-123, ports 18820-18823).
add_executable(terraloc_restart_check restart_check.cpp)
target_link_libraries(terraloc_restart_check PRIVATE terraloc_test_harness terraloc::client terraloc::common CLI11::CLI11
  PkgConfig::HTTPLIB nlohmann_json::nlohmann_json SQLite::SQLite3)
add_dependencies(terraloc_restart_check terraloc-server)
set(port 18820)
foreach(pair "cyclone;cyclone" "fastdds;fastdds" "fastdds;cyclone" "cyclone;fastdds")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  math(EXPR rdomain "120 + ${port} - 18820")
  # Same-vendor pairings keep their short names.
  if(srv STREQUAL cli)
    set(name restart.kill9_resumes.${srv})
    set(tag ${srv})
  else()
    set(name restart.kill9_resumes.${srv}_server.${cli}_clients)
    set(tag ${srv}-${cli})
  endif()
  add_test(NAME ${name}
    COMMAND terraloc_restart_check --server-bin $<TARGET_FILE:terraloc-server> --dds ${srv} --client-dds ${cli}
            --domain ${rdomain} --http-port ${port} --vehicles 20
            --state-db ${CMAKE_CURRENT_BINARY_DIR}/restart-${tag}.db --log ${CMAKE_CURRENT_BINARY_DIR}/restart-${tag})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150 LABELS integration)
  math(EXPR port "${port} + 1")
endforeach()

# Answer routing (docs/SERVICE.md): 4 participants, each receives only its own
# vehicles' answers, on every vendor pairing and with Cyclone write batching;
# the same ramp unrouted as the contrast (domains 200-204, ports 19200-19204).
set(route_domain 200)
set(route_port 19200)
foreach(pair "cyclone;cyclone" "cyclone;fastdds" "fastdds;cyclone" "fastdds;fastdds" "cyclone;cyclone;writebatch")
  list(GET pair 0 srv)
  list(GET pair 1 cli)
  list(LENGTH pair n)
  set(variant "")
  set(suffix "")
  if(n GREATER 2)
    set(variant writebatch)
    set(suffix .writebatch)
  endif()
  set(name loopback.answer_routing.${srv}_servers.${cli}_clients${suffix})
  add_test(NAME ${name}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/answer_routing_check.sh $<TARGET_FILE:terraloc-server>
            $<TARGET_FILE:terraloc> ${srv} ${cli} ${route_domain} ${route_port}
            ${CMAKE_CURRENT_BINARY_DIR}/answer-routing-${srv}-${cli}${suffix} ${variant})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 300 LABELS integration)
  math(EXPR route_domain "${route_domain} + 1")
  math(EXPR route_port "${route_port} + 1")
endforeach()
