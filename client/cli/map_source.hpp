// The `--map builtin|FILE` choice shared by the commands that read a map.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "map/attitude_map.hpp"

namespace terraloc::cli {

/// Adds `--map` (default "builtin") bound to `target`.
void add_map_option(CLI::App& cmd, std::string* target);

/// "builtin" → default_map(); otherwise load_map(path). Throws with the reason.
AttitudeMap resolve_map(const std::string& choice);

}  // namespace terraloc::cli
