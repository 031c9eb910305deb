// The server's effective configuration: the configuration file (or the
// defaults), the command-line flags over it, then the service's own defaults.
#pragma once

#include <string>

#include "app/command_line.hpp"
#include "core/status.hpp"
#include "server_config.hpp"

namespace terraloc::service {

/// Participant lease every server announces unless configured [s]: a killed
/// server's endpoints stay matched at the clients until it expires
/// (docs/RELIABILITY.md, "Crash and restart").
inline constexpr double kServerLeaseDuration_s = 2.0;

/// Applies the flags given on `line` over `cfg` (a given flag wins over the
/// file; an absent one leaves the file's value). The error is the one line
/// to log (e.g. "--dds must be cyclone or fastdds, not 'x'").
Result<ServerConfig> apply_cli_overrides(const CommandLine& line, ServerConfig cfg);

/// What the service sets itself once the sources are merged: the server id
/// (`default_server_id` when none was configured), the server transport role,
/// hot standby from ha.enabled, the lease (kServerLeaseDuration_s when 0).
void complete_server_config(ServerConfig& cfg, const std::string& default_server_id);

/// "<hostname>-<pid>" of this process.
std::string host_server_id();

/// The whole chain: load `line.config` (if any), apply the flags, complete,
/// validate. The error is the one line to log (the start exits with 2).
Result<ServerConfig> effective_server_config(const CommandLine& line);

}  // namespace terraloc::service
