// Resolution of the --map option.
#include "cli/map_option.hpp"

#include "cli/sensor_options.hpp"
#include "map/map_store.hpp"
#include "map/synth_network.hpp"

namespace terraloc::cli {

AttitudeMap load_map_option(const std::string& value) {
  if (value.empty() || value == kBuiltinMap) return default_map();
  auto m = load_map(value);
  if (!m) fail(m.error());
  return std::move(m).value();
}

}  // namespace terraloc::cli
