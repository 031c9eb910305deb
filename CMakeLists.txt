# terraloc — GPS-free terrain-based vehicle localization.
cmake_minimum_required(VERSION 3.22)
project(terraloc VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "GPS-free terrain-attitude vehicle localization")

option(TERRALOC_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(TERRALOC_WERROR "Treat compiler warnings as errors" OFF)
option(TERRALOC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(TERRALOC_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(TERRALOC_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; implies ASan+UBSan)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

include(cmake/TerralocOptions.cmake)
if(TERRALOC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TERRALOC_FUZZ needs clang (CC=clang-14 CXX=clang++-14)")
  endif()
  # A fuzz build instruments every target, generated DDS type code included,
  # for coverage (fuzzer-no-link) and ASan+UBSan; the fuzz programs add the
  # libFuzzer driver (-fsanitize=fuzzer) themselves.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
include(cmake/Embed.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
find_package(GeographicLib REQUIRED)
if(NOT TARGET GeographicLib::GeographicLib)
  add_library(GeographicLib::GeographicLib INTERFACE IMPORTED)
  set_target_properties(GeographicLib::GeographicLib PROPERTIES
    INTERFACE_LINK_LIBRARIES "${GeographicLib_LIBRARIES}"
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}")
endif()
find_package(fmt REQUIRED)
# cpp-httplib: the server's operator endpoint and `terraloc ctl` both use it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(server)
add_subdirectory(client)

if(TERRALOC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(TERRALOC_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(TERRALOC_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
