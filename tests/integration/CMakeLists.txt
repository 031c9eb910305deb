# Multi-process loopback runs: terraloc-server + a fleet through the client
# library, for every server/client vendor pairing. Each test has its own DDS
# domain so ctest -j2 can run them side by side; DDS is pinned to 127.0.0.1.
add_executable(terraloc_loopback_check loopback_check.cpp)
target_link_libraries(terraloc_loopback_check PRIVATE terraloc::client terraloc::common CLI11::CLI11)
add_dependencies(terraloc_loopback_check terraloc-server)

set(LOOPBACK_ENV
  "CYCLONEDDS_URI=file://${CMAKE_CURRENT_SOURCE_DIR}/cyclone-loopback.xml"
  "FASTRTPS_DEFAULT_PROFILES_FILE=${CMAKE_CURRENT_SOURCE_DIR}/fastdds-loopback.xml")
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

add_test(NAME common_has_no_dds COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_common_no_dds.sh ${PROJECT_SOURCE_DIR})

# The installed package: find_package(terraloc) + terraloc::client from outside.
add_test(NAME client_package_find_package
  COMMAND sh ${PROJECT_SOURCE_DIR}/tests/package/check_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} $<BOOL:${TERRALOC_SANITIZE}>)
set_tests_properties(client_package_find_package PROPERTIES
  ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_CURRENT_SOURCE_DIR}/cyclone-loopback.xml" TIMEOUT 180)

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

# Crash and restart: kill -9 the server mid-run, restart it on its state
# database, the fleet keeps streaming (domains 120/121, ports 18820/18821).
add_executable(terraloc_restart_check restart_check.cpp)
target_link_libraries(terraloc_restart_check PRIVATE terraloc::client terraloc::common CLI11::CLI11
  PkgConfig::HTTPLIB nlohmann_json::nlohmann_json SQLite::SQLite3)
add_dependencies(terraloc_restart_check terraloc-server)
set(port 18820)
foreach(v cyclone fastdds)
  math(EXPR rdomain "120 + ${port} - 18820")
  add_test(NAME restart.kill9_resumes.${v}
    COMMAND terraloc_restart_check --server-bin $<TARGET_FILE:terraloc-server> --dds ${v}
            --domain ${rdomain} --http-port ${port} --vehicles 20
            --state-db ${CMAKE_CURRENT_BINARY_DIR}/restart-${v}.db --log ${CMAKE_CURRENT_BINARY_DIR}/restart-${v})
  set_tests_properties(restart.kill9_resumes.${v} PROPERTIES ENVIRONMENT "${LOOPBACK_ENV}" TIMEOUT 150
    LABELS integration)
  math(EXPR port "${port} + 1")
endforeach()
