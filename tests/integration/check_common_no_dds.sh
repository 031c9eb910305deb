#!/bin/sh
# Fails when anything under common/ includes a DDS header or links a DDS library:
# the science must stay middleware-free (docs/ARCHITECTURE.md, STYLE.md).
root="${1:?usage: check_common_no_dds.sh SOURCE_DIR}"
hits=$(grep -rEn '#[[:space:]]*include[[:space:]]*[<"](dds/|fastdds/|fastrtps/|fastcdr/|terraloc_fastdds/|terraloc\.h|ddsc/|idl/)' "$root/common" 2>/dev/null)
links=$(grep -En 'CycloneDDS|ddsc|fastrtps|fastcdr|fastdds' "$root/common/CMakeLists.txt")
if [ -n "$hits$links" ]; then
  echo "common/ must not see DDS:"; echo "$hits"; echo "$links"; exit 1
fi
echo "common/: no DDS include or link"
