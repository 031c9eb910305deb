# Interface targets carrying the project's warning and sanitizer flags.
# Every terraloc target links terraloc::options; nothing is set globally.
add_library(terraloc_options INTERFACE)
add_library(terraloc::options ALIAS terraloc_options)
target_compile_features(terraloc_options INTERFACE cxx_std_20)
target_compile_options(terraloc_options INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wshadow -Wfloat-conversion>
  $<$<BOOL:${TERRALOC_WERROR}>:-Werror>)
if(TERRALOC_SANITIZE)
  # GCC's "undefined" group leaves out float-cast-overflow (clang's has it):
  # name it, since a NaN or huge double cast to an integer is a bug we look for.
  target_compile_options(terraloc_options INTERFACE
    -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined,float-cast-overflow)
  target_link_options(terraloc_options INTERFACE -fsanitize=address,undefined,float-cast-overflow)
endif()
