#!/bin/sh
# with_shared_data.sh DIR COMMAND...: runs COMMAND when DIR (real drives from
# ../shared/data, not part of the project) exists; otherwise says so and exits
# 77, which CTest reports as skipped (SKIP_RETURN_CODE).
dir=$1
shift
if [ ! -d "$dir" ]; then
  echo "skipped: shared data $dir not found (the real drives live beside the checkout in ../shared/data)"
  exit 77
fi
exec "$@"
