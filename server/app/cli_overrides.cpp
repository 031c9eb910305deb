// Command-line flags over the loaded configuration, in the documented order.
#include "app/cli_overrides.hpp"

#include <unistd.h>

#include <utility>

namespace terraloc::service {

Result<ServerConfig> apply_cli_overrides(const CommandLine& a, ServerConfig cfg) {
  if (!a.map.empty()) cfg.map = a.map;
  if (!a.dds.empty()) {
    const auto v = parse_vendor(a.dds);
    if (!v) return Error{"--dds must be cyclone or fastdds, not '" + a.dds + "'"};
    cfg.transport.vendor = *v;
  }
  if (a.domain) cfg.transport.domain = *a.domain;
  if (!a.security_dir.empty())
    cfg.transport.security = SecurityFiles::from_directory(a.security_dir, a.identity);
  if (a.workers) cfg.sessions.workers = *a.workers;
  if (a.inactivity_timeout_s) cfg.sessions.inactivity_timeout_s = *a.inactivity_timeout_s;
  if (a.http_port) cfg.http.port = *a.http_port;
  if (a.no_http) cfg.http.enabled = false;
  if (a.batch) cfg.transport.batch = true;
  if (!a.http_address.empty()) cfg.http.address = a.http_address;
  if (!a.server_id.empty()) cfg.server_id = a.server_id;
  if (!a.ha_role.empty()) {
    const auto r = parse_ha_role(a.ha_role);
    if (!r) return Error{"--ha-role must be primary or standby, not '" + a.ha_role + "'"};
    cfg.ha.enabled = true;
    cfg.ha.role = *r;
  }
  if (a.regions) cfg.shard.regions = *a.regions;
  if (!a.own.empty()) cfg.shard.own = a.own;
  if (!a.backup.empty()) cfg.shard.backup = a.backup;
  if (!a.coordinator.empty()) cfg.shard.coordinator = a.coordinator;
  if (!a.state_db.empty()) cfg.state.path = a.state_db;
  if (a.checkpoint_interval_s) cfg.state.checkpoint_interval_s = *a.checkpoint_interval_s;
  if (a.state_move_aside) cfg.state.move_aside_bad_file = true;
  cfg.sessions.checkpoint_interval_s = cfg.state.checkpoint_interval_s;
  return cfg;
}

void complete_server_config(ServerConfig& cfg, const std::string& default_server_id) {
  if (cfg.server_id.empty()) cfg.server_id = default_server_id;
  cfg.transport.role = TransportRole::kServer;
  cfg.transport.hot_standby = cfg.ha.enabled;
  // Meanwhile a Fast DDS 2.9 client's reliable writers keep every sample for
  // the dead reader, and once their keep-last histories are full each write
  // costs O(history) (the client falls behind and loses answers), then they
  // stall for seconds releasing it all.
  if (cfg.transport.lease_duration_s == 0.0) cfg.transport.lease_duration_s = kServerLeaseDuration_s;
}

std::string host_server_id() {
  char host[128] = {};
  gethostname(host, sizeof host - 1);
  return std::string(host) + "-" + std::to_string(getpid());
}

Result<ServerConfig> effective_server_config(const CommandLine& line) {
  ServerConfig cfg;
  if (!line.config.empty()) {
    auto c = load_server_config(line.config, cfg);
    if (!c) return Error{c.error()};
    cfg = std::move(c).value();
  }
  auto merged = apply_cli_overrides(line, std::move(cfg));
  if (!merged) return merged;
  ServerConfig out = std::move(merged).value();
  complete_server_config(out, out.server_id.empty() ? host_server_id() : std::string());
  if (const Status st = out.IsValid(); !st) return Error{"invalid configuration: " + st.error()};
  return out;
}

}  // namespace terraloc::service
