#!/usr/bin/env bash
# The client (library and tools) includes no server code: the wire both use
# lives in idl/ (docs/ARCHITECTURE.md, "The wire layer"). Usage: SCRIPT SOURCE_DIR
set -euo pipefail
cd "$1"
hits=$(grep -rn '#include' client/ | grep 'server/' || true)
if [ -n "$hits" ]; then
  echo "client/ includes server code:" >&2
  echo "$hits" >&2
  exit 1
fi
# No client target links a server library or puts server/ on its include path.
if grep -n 'terraloc_\(session\|ops\|ha\|state\|server_config\)\|server/' client/CMakeLists.txt; then
  echo "client/CMakeLists.txt names a server library or directory" >&2
  exit 1
fi
echo "client/ is independent of server/"
