// The terraloc-server flags (CLI11), their help texts and range checks.
#include "app/command_line.hpp"

#include <CLI/CLI.hpp>
#include <cmath>

namespace terraloc::service {
namespace {

/// A flag's number must be finite (CLI::Range lets NaN through: no comparison fails).
const CLI::Validator kFinite(
    [](std::string& s) {
      double v = 0;
      return CLI::detail::lexical_cast(s, v) && std::isfinite(v) ? std::string{}
                                                                 : "must be a finite number, not '" + s + "'";
    },
    "FINITE");

}  // namespace

void add_server_flags(CLI::App& app, CommandLine& a) {
  app.set_version_flag("--version", "terraloc-server 0.1.0");
  app.add_option("--map", a.map, "Terrain map database, or 'builtin' (default)");
  app.add_option("--dds", a.dds, "DDS implementation: cyclone|fastdds (default cyclone)");
  app.add_option("--domain", a.domain, "DDS domain id (default 0)")->check(CLI::Range(0, 232));
  app.add_option("--security-dir", a.security_dir,
                 "DDS Security: directory written by scripts/security-init (default: unsecured)");
  app.add_option("--identity", a.identity, "DDS Security: identity in --security-dir")->capture_default_str();
  app.add_option("--config", a.config,
                 "Configuration file, YAML (.yaml/.yml) or JSON (keys: docs/SERVICE.md)");
  app.add_option("--workers", a.workers, "Tracker worker threads (default 2)")->check(CLI::Range(1, 256));
  app.add_option("--inactivity-timeout", a.inactivity_timeout_s,
                 "Close sessions silent this long [s] (0: never)")
      ->check(kFinite)
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--log-level", a.log_level, "trace|debug|info|warn|error|critical|off")
      ->capture_default_str()
      ->transform(
          CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}, CLI::ignore_case));
  app.add_option("--http-port", a.http_port, "Operator HTTP port on loopback (default 8642; 0: any free)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--http-address", a.http_address, "Operator HTTP bind address (default 127.0.0.1)");
  app.add_flag("--no-http", a.no_http, "Disable the operator HTTP endpoint");
  app.add_flag("--batch", a.batch,
               "Also accept fleet batches (dds.batch: AttitudeBatch in, EstimateBatch out; docs/SERVICE.md)");
  app.add_option("--ha-role", a.ha_role,
                 "Join a hot-standby group as primary|standby (enables ha; other keys: docs/SERVICE.md)");
  app.add_option("--server-id", a.server_id,
                 "Server id in the API, status and heartbeats (default <hostname>-<pid>)");
  app.add_option("--regions", a.regions,
                 "Shard: split the map into this many regions (0: unsharded; docs/OPERATIONS.md)")
      ->check(CLI::Range(0, 64));
  app.add_option("--own", a.own, "Shard: regions this server is the configured owner of (e.g. --own 0 1): taken when free, asked back when a backup holds them");
  app.add_option("--backup", a.backup,
                 "Shard: regions this server takes when their key in the registry is free (their owner's "
                 "lease expired)");
  app.add_option("--coordinator", a.coordinator,
                 "Shard: the region registry, etcd's client URL (e.g. http://127.0.0.1:2379); required with "
                 "--regions");
  app.add_option("--state-db", a.state_db,
                 "State database (SQLite): sessions are checkpointed to it and resumed from it at start");
  app.add_option("--checkpoint-interval", a.checkpoint_interval_s,
                 "Seconds between checkpoints of changed sessions (default 1)")
      ->check(kFinite)
      ->check(CLI::Range(0.05, 3600.0));
  app.add_flag(
      "--state-move-aside", a.state_move_aside,
      "If the state database is corrupt or not ours, rename it to <file>.bad-<time> and start fresh");
  app.add_flag("--print-config", a.print_config, "Print a configuration file with every default and exit");
  app.add_flag("--check-config", a.check_config,
               "Validate the configuration and load the map, print a summary and exit (0: ok, 2: error)");
}

}  // namespace terraloc::service
