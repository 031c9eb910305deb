// Fuzz target: the terraloc-server configuration document (YAML or JSON; the
// first byte picks which) read over the defaults, then validated.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "server_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  using terraloc::service::ConfigFormat;
  const ConfigFormat format = (data[0] & 1) ? ConfigFormat::kYaml : ConfigFormat::kJson;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  auto c = terraloc::service::parse_server_config(text, format, terraloc::service::ServerConfig{}, "fuzz");
  if (!c) {
    if (c.error().empty()) std::abort();
    return 0;
  }
  if (const terraloc::Status st = c->IsValid(); !st && st.error().empty()) std::abort();
  return 0;
}
