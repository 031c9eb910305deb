// Resolution of `--map builtin|FILE`.
#include "cli/map_source.hpp"

#include "cli/sensor_options.hpp"
#include "map/map_store.hpp"

namespace terraloc::cli {

void add_map_option(CLI::App& cmd, std::string* target) {
  cmd.add_option("--map", *target,
                 "Terrain map: 'builtin' (3x3-block grid, class B, seed 1) or a .db file from `terraloc map synth`/`import-survey`")
      ->capture_default_str();
}

AttitudeMap resolve_map(const std::string& choice) {
  auto m = open_map(choice);
  if (!m) fail(m.error());
  return std::move(m).value();
}

}  // namespace terraloc::cli
