#!/bin/sh
# Installs the build into a scratch prefix and builds + runs a consumer that
# uses find_package(terraloc) and terraloc::client.
set -eu
build="${1:?usage: check_package.sh BUILD_DIR SOURCE_DIR [SANITIZE]}"; src="${2:?}"; sanitize="${3:-0}"
# A sanitizer build's library needs the consumer built with the same runtime.
flags=""; [ "$sanitize" = "1" ] && flags="-fsanitize=address,undefined"
work="$build/package-check"; rm -rf "$work"; mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$src/tests/package/consumer" -B "$work/consumer" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$flags" >/dev/null
cmake --build "$work/consumer" >/dev/null
LD_LIBRARY_PATH="$work/prefix/lib" "$work/consumer/consumer"
