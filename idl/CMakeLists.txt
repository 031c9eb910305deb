# Topic types generated once per DDS vendor: Cyclone (idlc, C) into
# terraloc_idl_cyclone, Fast DDS (fastddsgen, C++) into terraloc_idl_fastdds.
# Both are static, position-independent (the client library is shared).
find_package(CycloneDDS REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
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
