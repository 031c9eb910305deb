// The shared --map option: `builtin` (the default network compiled into
// terraloc) or a terrain map database file.
#pragma once

#include <string>

#include "map/attitude_map.hpp"

namespace terraloc::cli {

inline constexpr const char* kBuiltinMap = "builtin";

/// Loads the map named by a --map value; throws std::runtime_error with the
/// loader's message (missing, corrupt, wrong version...).
AttitudeMap load_map_option(const std::string& value);

}  // namespace terraloc::cli
