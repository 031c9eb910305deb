// The terraloc-server command line: the flags, and the values they carry
// (each override unset unless given, so a configuration file's value stands).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace terraloc::service {

/// What the command line said. Overrides stay unset (empty, nullopt, false)
/// unless given: a given value is range-checked by its flag, never ignored.
struct CommandLine {
  std::string map, dds, config, http_address, server_id, ha_role;
  std::string security_dir, identity = "server";
  std::optional<std::uint32_t> regions, domain, workers;
  std::vector<std::uint32_t> own, backup;
  std::string coordinator;
  std::optional<double> inactivity_timeout_s, checkpoint_interval_s;
  std::optional<int> http_port;
  bool no_http = false;
  bool batch = false;
  std::string state_db;
  bool state_move_aside = false;
  // Not configuration: what to do and how much to log.
  bool print_config = false;
  bool check_config = false;
  std::string log_level = "info";
};

/// Registers every terraloc-server flag on `app`, writing into `line`
/// (which must outlive the parse).
void add_server_flags(CLI::App& app, CommandLine& line);

}  // namespace terraloc::service
