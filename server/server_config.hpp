// terraloc-server configuration: a YAML (.yaml/.yml) or JSON file whose keys
// mirror the command-line options; the command line overrides the file.
// Every key is optional; unknown keys and wrong types are errors naming them.
#pragma once

#include <string>

#include "core/status.hpp"
#include "wire/options.hpp"
#include "wire_names.hpp"
#include "ha/hot_standby.hpp"
#include "ops/ops_http.hpp"
#include "session/region_ownership.hpp"
#include "session/session_manager.hpp"
#include "state/state_store.hpp"

namespace terraloc::service {

struct ServerConfig {
  std::string map = "builtin";  ///< "builtin" or a terrain map database file
  TransportOptions transport;   ///< vendor, domain, depths, writer limits
  SessionManagerOptions sessions;
  double status_interval_s = 10.0;  ///< period of the status log line (0: off)
  OpsHttpOptions http;              ///< operator endpoint (loopback:8642 by default)
  StateOptions state;               ///< state database (checkpoints); off without a path
  std::string server_id;            ///< reported by the API; empty: "<hostname>-<pid>"
  HotStandbyOptions ha;             ///< hot-standby group (off by default)
  ShardOptions shard;               ///< regions served (absent: unsharded)

  Status IsValid() const;
};

enum class ConfigFormat { kJson, kYaml };

/// Reads `path` over `base` (YAML for .yaml/.yml, JSON otherwise); errors name the file and key.
Result<ServerConfig> load_server_config(const std::string& path, ServerConfig base);

/// Parses a configuration document `text` over `base`; errors start with
/// `origin` (e.g. "config 'x.yaml'") and name the key. Relative file paths in
/// it (dds.security) are taken from `base_dir` ("": the working directory).
Result<ServerConfig> parse_server_config(const std::string& text, ConfigFormat format, ServerConfig base,
                                         const std::string& origin = "config", const std::string& base_dir = "");

/// An example document with every key at its default (for docs and --print-config).
std::string default_config_json();

}  // namespace terraloc::service
