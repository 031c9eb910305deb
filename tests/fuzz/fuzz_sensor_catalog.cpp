// Fuzz target: a user-supplied sensor catalog (JSON, `--sensors FILE`),
// merged over the built-in one as the CLI does.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "sensor/sensor_catalog.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto r = terraloc::SensorCatalog::parse(text, "fuzz.json");
  if (!r) {
    if (r.error().empty()) std::abort();
    return 0;
  }
  terraloc::SensorCatalog cat = terraloc::SensorCatalog::builtin();
  cat.merge(*r);
  for (const auto& p : r->profiles()) {
    if (cat.find(p.name) == nullptr || !p.gyro.IsValid()) std::abort();
  }
  (void)cat.names();
  return 0;
}
