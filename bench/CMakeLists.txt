# Google Benchmark programs; results go to docs/PERFORMANCE.md.
add_executable(terraloc_bench_common common_bench.cpp)
target_link_libraries(terraloc_bench_common PRIVATE terraloc::common benchmark::benchmark)
add_executable(terraloc_bench_map map_bench.cpp)
target_link_libraries(terraloc_bench_map PRIVATE terraloc::common benchmark::benchmark)
add_executable(terraloc_bench_track track_bench.cpp)
target_link_libraries(terraloc_bench_track PRIVATE terraloc::common benchmark::benchmark)
# The server's per-sample path without DDS (links the session library; server/ files unchanged).
add_executable(terraloc_bench_server_path server_path_bench.cpp)
target_link_libraries(terraloc_bench_server_path PRIVATE terraloc_session benchmark::benchmark)
# Checkpoint and recovery cost of the state database (plain program, table on stdout).
add_executable(terraloc_bench_state state_bench.cpp)
target_link_libraries(terraloc_bench_state PRIVATE terraloc_state CLI11::CLI11)
# Bare DDS receive+write through the server's transport, no tracker (CPU reference for terraloc-server).
add_executable(terraloc_bench_dds_echo dds_echo.cpp)
target_link_libraries(terraloc_bench_dds_echo PRIVATE terraloc_wire CLI11::CLI11)
# Trackers resumed or continued across a sample gap (plain program, tables on stdout;
# docs/SCIENCE.md and docs/RELIABILITY.md): `sweep` and `gap`.
add_executable(terraloc_bench_resume resume_bench.cpp)
target_link_libraries(terraloc_bench_resume PRIVATE terraloc::common CLI11::CLI11)
