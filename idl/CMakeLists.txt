# The wire layer: the topic types generated once per DDS vendor (Cyclone:
# idlc, C, into terraloc_idl_cyclone; Fast DDS: fastddsgen, C++, into
# terraloc_idl_fastdds), and terraloc_wire on top of them: the messages the
# wire carries, the conversions, security, fleet batching, the topic plan and
# the role endpoints (server, vehicle, operator) of each vendor. Server and
# client both link terraloc_wire; neither reaches into the other.
# Everything here is static and position-independent (the client library is shared).
find_package(CycloneDDS REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(Threads REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# Cyclone: idlc_generate gives an INTERFACE target carrying the generated .c;
# compile it into exactly one static library (else duplicate *_desc symbols).
idlc_generate(TARGET terraloc_idl_cyclone_gen FILES terraloc.idl DEFAULT_EXTENSIBILITY final)
add_library(terraloc_idl_cyclone STATIC)
# PRIVATE: the generated sources must not propagate to consumers.
target_link_libraries(terraloc_idl_cyclone PRIVATE terraloc_idl_cyclone_gen PUBLIC CycloneDDS::ddsc)
target_include_directories(terraloc_idl_cyclone PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
set_target_properties(terraloc_idl_cyclone PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE C)

# Fast DDS: fastddsgen has no CMake helper; generate into the build tree.
# Its header is also called terraloc.h: include it as terraloc_fastdds/terraloc.h.
set(FAST_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen/terraloc_fastdds)
set(FAST_SRCS ${FAST_OUT}/terraloc.cxx ${FAST_OUT}/terralocPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${FAST_SRCS} ${FAST_OUT}/terraloc.h ${FAST_OUT}/terralocPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${FAST_OUT}
  COMMAND ${FASTDDSGEN} -replace -d ${FAST_OUT} ${CMAKE_CURRENT_SOURCE_DIR}/terraloc.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/terraloc.idl
  COMMENT "fastddsgen terraloc.idl"
  VERBATIM)
add_library(terraloc_idl_fastdds STATIC ${FAST_SRCS})
target_include_directories(terraloc_idl_fastdds PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_link_libraries(terraloc_idl_fastdds PUBLIC fastrtps fastcdr)
set_target_properties(terraloc_idl_fastdds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The messages alone (plain C++, no DDS): for code that speaks them without
# an endpoint, such as the server's session manager.
add_library(terraloc_wire_messages INTERFACE)
target_include_directories(terraloc_wire_messages INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# The endpoints. The generated IDL types stay PRIVATE: consumers see messages only.
add_library(terraloc_wire STATIC
  wire/options.cpp
  wire/security.cpp
  wire/batching.cpp
  wire/topic_plan.cpp
  wire/endpoints.cpp
  wire/cyclone_convert.cpp
  wire/cyclone_endpoints.cpp
  wire/fastdds_convert.cpp
  wire/fastdds_endpoints.cpp
)
add_library(terraloc::wire ALIAS terraloc_wire)
target_link_libraries(terraloc_wire
  PUBLIC terraloc_wire_messages terraloc_status terraloc::options Threads::Threads
  PRIVATE terraloc_idl_cyclone terraloc_idl_fastdds)
set_target_properties(terraloc_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)
