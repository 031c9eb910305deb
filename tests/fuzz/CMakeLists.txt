# libFuzzer targets, one per parser of file or network input (TERRALOC_FUZZ=ON,
# clang). Seed corpora: corpus/<target>/; run them with scripts/fuzz.
set(TERRALOC_FUZZERS)
function(terraloc_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set(TERRALOC_FUZZERS ${TERRALOC_FUZZERS} ${name} PARENT_SCOPE)
endfunction()

terraloc_fuzzer(fuzz_map_db terraloc::common)
terraloc_fuzzer(fuzz_survey_csv terraloc::common)
terraloc_fuzzer(fuzz_gyro_log terraloc::common)
terraloc_fuzzer(fuzz_attitude_log terraloc::common)
terraloc_fuzzer(fuzz_sensor_catalog terraloc::common)
terraloc_fuzzer(fuzz_server_config terraloc_server_config)
terraloc_fuzzer(fuzz_session terraloc_session)
terraloc_fuzzer(fuzz_cdr_fastdds terraloc_wire terraloc_idl_fastdds)
terraloc_fuzzer(fuzz_cdr_cyclone terraloc_wire terraloc_idl_cyclone)

add_custom_target(terraloc_fuzzers DEPENDS ${TERRALOC_FUZZERS})

# Regression: every committed corpus input once (no fuzzing), as a CTest test
# (ctest --test-dir build-fuzz -L fuzz).
foreach(f ${TERRALOC_FUZZERS})
  add_test(NAME fuzz.corpus.${f}
           COMMAND ${f} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${f})
  set_tests_properties(fuzz.corpus.${f} PROPERTIES TIMEOUT 300 LABELS fuzz)
endforeach()
