// Parsing of the server configuration: YAML (yaml-cpp) or JSON (nlohmann),
// both read into one JSON tree and validated by the same code.
#include "server_config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <yaml-cpp/yaml.h>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <utility>

namespace terraloc::service {
namespace {

using nlohmann::json;

/// True when `v` is an integer that T can hold. nlohmann's get<T>() would
/// otherwise cast a float or an out-of-range integer (undefined for 1e300,
/// wrapping for -1 into size_t).
template <typename T>
bool integer_fits(const json& v) {
  if (v.is_number_unsigned()) return std::in_range<T>(v.get<std::uint64_t>());
  if (v.is_number_integer()) return std::in_range<T>(v.get<std::int64_t>());
  return false;
}

template <typename T>
void get(const json& j, const char* key, T& out) {
  if (!j.contains(key)) return;
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    const json& v = j.at(key);
    if (v.is_number() && !integer_fits<T>(v))
      throw std::runtime_error("key '" + std::string(key) + "' must be an integer in [" +
                               std::to_string(std::numeric_limits<T>::min()) + ", " +
                               std::to_string(std::numeric_limits<T>::max()) + "], not " + v.dump());
  }
  try {
    out = j.at(key).get<T>();
  } catch (const json::type_error&) {
    throw std::runtime_error("key '" + std::string(key) + "' has the wrong type (" + j.at(key).type_name() +
                             ")");
  }
}

/// Limits of a configuration document: a real one has ~60 keys, 4 levels.
constexpr std::size_t kMaxConfigBytes = 1 << 20;
constexpr std::size_t kMaxConfigNodes = 10000;
constexpr int kMaxConfigDepth = 32;

/// YAML scalars become booleans, integers, floats or strings, like JSON's.
/// An alias is expanded where it is used, so a document of a few lines can
/// name billions of nodes or itself: every node expanded counts against
/// kMaxConfigNodes and the nesting against kMaxConfigDepth.
json yaml_to_json(const YAML::Node& n, std::size_t& budget, int depth = 0) {
  if (depth > kMaxConfigDepth)
    throw std::runtime_error("nested deeper than " + std::to_string(kMaxConfigDepth) +
                             " levels (an alias that contains itself?)");
  if (budget == 0)
    throw std::runtime_error("more than " + std::to_string(kMaxConfigNodes) +
                             " nodes once its aliases are expanded");
  --budget;
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      json o = json::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = yaml_to_json(kv.second, budget, depth + 1);
      return o;
    }
    case YAML::NodeType::Sequence: {
      json a = json::array();
      for (const auto& e : n) a.push_back(yaml_to_json(e, budget, depth + 1));
      return a;
    }
    case YAML::NodeType::Scalar: {
      const std::string v = n.Scalar();
      if (n.Tag() == "!") return v;  // quoted: always a string
      if (v == "true" || v == "false") return v == "true";
      // YAML 1.2's spellings of the non-finite floats (check_finite refuses them by key).
      for (const char* inf : {".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"})
        if (v == inf) return std::numeric_limits<double>::infinity();
      for (const char* inf : {"-.inf", "-.Inf", "-.INF"})
        if (v == inf) return -std::numeric_limits<double>::infinity();
      if (v == ".nan" || v == ".NaN" || v == ".NAN") return std::numeric_limits<double>::quiet_NaN();
      char* end = nullptr;
      const long long i = std::strtoll(v.c_str(), &end, 10);
      if (!v.empty() && *end == '\0') return i;
      const double d = std::strtod(v.c_str(), &end);
      if (!v.empty() && *end == '\0') return d;
      return v;
    }
    default:
      return nullptr;
  }
}

/// Every number in the document finite: a key's own range check then says
/// what is allowed ("nan" and ".inf" parse as doubles).
void check_finite(const json& j, const std::string& where) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) check_finite(v, where.empty() ? k : where + "." + k);
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) check_finite(j[i], where + "[" + std::to_string(i) + "]");
  } else if (j.is_number_float() && !std::isfinite(j.get<double>())) {
    throw std::runtime_error("key '" + where + "' must be a finite number, not " +
                             (std::isnan(j.get<double>()) ? "nan" : j.get<double>() > 0 ? "inf" : "-inf"));
  }
}

bool has_yaml_extension(const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot);
  return ext == ".yaml" || ext == ".yml";
}

void check_keys(const json& j, const std::string& where, std::initializer_list<const char*> known) {
  if (!j.is_object()) throw std::runtime_error(where + " must be an object");
  for (const auto& [k, v] : j.items()) {
    bool ok = false;
    for (const char* n : known) ok = ok || k == n;
    if (!ok) throw std::runtime_error("unknown key '" + where + "." + k + "'");
  }
}

/// dds.security: a security-init directory + identity, and/or explicit files
/// (which override the directory's). Relative paths are taken from the
/// configuration file's directory.
void read_security(const json& s, const std::filesystem::path& base, SecurityFiles& out) {
  check_keys(s, "dds.security",
             {"dir", "identity", "identity_ca", "identity_certificate", "private_key", "permissions_ca",
              "governance", "permissions"});
  auto resolve = [&](std::string p) {
    return p.empty() || std::filesystem::path(p).is_absolute() ? p : (base / p).string();
  };
  std::string dir, identity = "server";
  get(s, "dir", dir);
  get(s, "identity", identity);
  if (!dir.empty()) out = SecurityFiles::from_directory(resolve(dir), identity);
  const std::pair<const char*, std::string*> files[] = {
      {"identity_ca", &out.identity_ca},       {"identity_certificate", &out.identity_certificate},
      {"private_key", &out.private_key},       {"permissions_ca", &out.permissions_ca},
      {"governance", &out.governance},         {"permissions", &out.permissions}};
  for (const auto& [key, field] : files) {
    if (!s.contains(key)) continue;
    get(s, key, *field);
    *field = resolve(*field);
  }
}

}  // namespace

Status ServerConfig::IsValid() const {
  if (map.empty()) {
    return Error{"map must be 'builtin' or a file"};
  }
  if (!(status_interval_s >= 0 && status_interval_s <= 86400)) {
    return Error{"status_interval_s must be in [0, 86400] (0: no status lines)"};
  }
  if (const Status st = transport.IsValid(); !st) {
    return Error{"dds: " + st.error()};
  }
  if (const Status st = sessions.IsValid(); !st) {
    return Error{"sessions: " + st.error()};
  }
  if (const Status st = http.IsValid(); !st) {
    return Error{"http: " + st.error()};
  }
  if (const Status st = ha.IsValid(); !st) {
    return Error{"ha: " + st.error()};
  }
  if (ha.enabled && server_id.size() > kMaxServerIdLength) {
    return Error{"server_id must be at most 64 characters with ha.enabled"};
  }
  if (Status st = shard.IsValid(); !st) return st;
  if (const Status st = state.IsValid(); !st) {
    return Error{"state: " + st.error()};
  }
  return Status::Ok();
}

Result<ServerConfig> load_server_config(const std::string& path, ServerConfig base) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(st)) return Error{"config '" + path + "': cannot open (no such file)"};
  if (!std::filesystem::is_regular_file(st)) return Error{"config '" + path + "': not a regular file"};
  if (std::filesystem::file_size(path, ec) > kMaxConfigBytes)
    return Error{"config '" + path + "': larger than " + std::to_string(kMaxConfigBytes >> 10) + " KiB"};
  std::ifstream in(path);
  if (!in) return Error{"config '" + path + "': cannot open"};
  std::string text(kMaxConfigBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxConfigBytes)  // grew while read
    return Error{"config '" + path + "': larger than " + std::to_string(kMaxConfigBytes >> 10) + " KiB"};
  return parse_server_config(text, has_yaml_extension(path) ? ConfigFormat::kYaml : ConfigFormat::kJson,
                             std::move(base), "config '" + path + "'",
                             std::filesystem::path(path).parent_path().string());
}

Result<ServerConfig> parse_server_config(const std::string& text, ConfigFormat format, ServerConfig c,
                                         const std::string& origin, const std::string& base_dir) {
  try {
    if (text.size() > kMaxConfigBytes)
      return Error{origin + ": larger than " + std::to_string(kMaxConfigBytes >> 10) + " KiB"};
    json j;
    if (format == ConfigFormat::kYaml) {
      try {
        std::size_t budget = kMaxConfigNodes;
        j = yaml_to_json(YAML::Load(text), budget);
      } catch (const YAML::Exception& e) {
        return Error{origin + ": not valid YAML: " + e.what()};
      }
    } else {
      std::size_t nodes = 0;
      // The SAX callback sees every value before it is built: too deep or too
      // many and the parse stops there.
      j = json::parse(text, [&](int d, json::parse_event_t ev, json&) {
        if (ev == json::parse_event_t::value || ev == json::parse_event_t::object_start ||
            ev == json::parse_event_t::array_start)
          ++nodes;
        if (d > kMaxConfigDepth)
          throw std::runtime_error("nested deeper than " + std::to_string(kMaxConfigDepth) + " levels");
        if (nodes > kMaxConfigNodes)
          throw std::runtime_error("more than " + std::to_string(kMaxConfigNodes) + " nodes");
        return true;
      });
    }
    check_finite(j, "");
    check_keys(j, "",
               {"map", "dds", "sessions", "tracker", "input", "status_interval_s", "http", "server_id", "ha",
                "shard", "state"});
    if (j.contains("shard")) {
      const json& h = j["shard"];
      if (h.is_object() && h.contains("takeover_s"))
        throw std::runtime_error(
            "shard.takeover_s: region ownership follows etcd leases now; set shard.lease_ttl_s (and "
            "shard.coordinator) instead");
      check_keys(h, "shard",
                 {"regions", "own", "backup", "coordinator", "prefix", "lease_ttl_s", "poll_s", "request_timeout_s",
                  "hold_s", "claim_wait_s"});
      get(h, "regions", c.shard.regions);
      get(h, "own", c.shard.own);
      get(h, "backup", c.shard.backup);
      get(h, "coordinator", c.shard.coordinator);
      get(h, "prefix", c.shard.prefix);
      get(h, "lease_ttl_s", c.shard.lease_ttl_s);
      get(h, "poll_s", c.shard.poll_s);
      get(h, "request_timeout_s", c.shard.request_timeout_s);
      get(h, "hold_s", c.shard.hold_s);
      get(h, "claim_wait_s", c.shard.claim_wait_s);
    }
    get(j, "map", c.map);
    get(j, "server_id", c.server_id);
    if (j.contains("http")) {
      const json& h = j["http"];
      check_keys(h, "http",
                 {"enabled", "address", "port", "max_connections", "threads", "idle_timeout_s", "write_timeout_s",
                  "keep_alive_max_requests", "max_head_bytes"});
      get(h, "enabled", c.http.enabled);
      get(h, "address", c.http.address);
      get(h, "port", c.http.port);
      HttpConnectionLimits& l = c.http.limits;
      get(h, "max_connections", l.max_connections);
      get(h, "threads", l.threads);
      get(h, "idle_timeout_s", l.idle_timeout_s);
      get(h, "write_timeout_s", l.write_timeout_s);
      get(h, "keep_alive_max_requests", l.keep_alive_max_requests);
      get(h, "max_head_bytes", l.max_head_bytes);
    }
    get(j, "status_interval_s", c.status_interval_s);
    if (j.contains("ha")) {
      const json& h = j["ha"];
      check_keys(h, "ha",
                 {"enabled", "role", "priority", "heartbeat_interval_s", "takeover_after_s",
                  "startup_grace_s", "replay_depth", "replay_margin", "replay_window_s"});
      get(h, "enabled", c.ha.enabled);
      if (h.contains("role")) {
        std::string r;
        get(h, "role", r);
        const auto role = parse_ha_role(r);
        if (!role) return Error{origin + ": ha.role must be primary or standby, not '" + r + "'"};
        c.ha.role = *role;
      }
      get(h, "priority", c.ha.priority);
      get(h, "heartbeat_interval_s", c.ha.heartbeat_interval_s);
      get(h, "takeover_after_s", c.ha.takeover_after_s);
      get(h, "startup_grace_s", c.ha.startup_grace_s);
      get(h, "replay_depth", c.ha.replay_depth);
      get(h, "replay_margin", c.ha.replay_margin);
      get(h, "replay_window_s", c.ha.replay_window_s);
    }
    if (j.contains("state")) {
      const json& st = j["state"];
      check_keys(st, "state", {"path", "checkpoint_interval_s", "synchronous", "move_aside_bad_file"});
      get(st, "path", c.state.path);
      get(st, "checkpoint_interval_s", c.state.checkpoint_interval_s);
      get(st, "synchronous", c.state.synchronous);
      get(st, "move_aside_bad_file", c.state.move_aside_bad_file);
    }
    if (j.contains("dds")) {
      const json& d = j["dds"];
      check_keys(d, "dds",
                 {"vendor", "domain", "history_depth", "estimate_depth", "control_depth", "writer_max_instances",
                  "take_batch", "receive_coalesce_us", "security", "lease_duration_s", "batch", "batch_depth",
                  "route_answers"});
      if (d.contains("vendor")) {
        std::string name;
        get(d, "vendor", name);
        const auto v = parse_vendor(name);
        if (!v) return Error{origin + ": dds.vendor must be cyclone or fastdds"};
        c.transport.vendor = *v;
      }
      get(d, "domain", c.transport.domain);
      get(d, "history_depth", c.transport.history_depth);
      get(d, "estimate_depth", c.transport.estimate_depth);
      get(d, "control_depth", c.transport.control_depth);
      get(d, "writer_max_instances", c.transport.writer_max_instances);
      get(d, "take_batch", c.transport.take_batch);
      if (d.contains("receive_coalesce_us")) {
        std::int64_t us = 0;
        get(d, "receive_coalesce_us", us);
        c.transport.receive_coalesce = std::chrono::microseconds(us);
      }
      if (d.contains("security")) read_security(d["security"], base_dir, c.transport.security);
      get(d, "lease_duration_s", c.transport.lease_duration_s);
      get(d, "batch", c.transport.batch);
      get(d, "batch_depth", c.transport.batch_depth);
      get(d, "route_answers", c.transport.route_answers);
    }
    if (j.contains("sessions")) {
      const json& s = j["sessions"];
      check_keys(s, "sessions",
                 {"workers", "queue_capacity", "inactivity_timeout_s", "estimate_release_s", "open_on_first_sample",
                  "default_sensor", "default_mode", "default_rate_hz", "max_sessions"});
      get(s, "max_sessions", c.sessions.max_sessions);
      get(s, "workers", c.sessions.workers);
      get(s, "queue_capacity", c.sessions.queue_capacity);
      get(s, "inactivity_timeout_s", c.sessions.inactivity_timeout_s);
      get(s, "estimate_release_s", c.sessions.estimate_release_s);
      get(s, "open_on_first_sample", c.sessions.open_on_first_sample);
      get(s, "default_sensor", c.sessions.defaults.sensor_profile);
      get(s, "default_rate_hz", c.sessions.defaults.rate_hz);
      if (s.contains("default_mode")) {
        std::string name;
        get(s, "default_mode", name);
        const auto m = parse_attitude_mode(name);
        if (!m) return Error{origin + ": sessions.default_mode must be direct or strapdown"};
        c.sessions.defaults.attitude_mode = *m;
      }
    }
    if (j.contains("input")) {
      const json& ij = j["input"];
      InputPolicy& p = c.sessions.defaults.input;
      check_keys(ij, "input",
                 {"max_abs_pitch_deg", "max_abs_roll_deg", "max_gap_s", "rate_limit_factor", "rate_burst_s",
                  "log_interval_s"});
      get(ij, "max_abs_pitch_deg", p.max_abs_pitch_deg);
      get(ij, "max_abs_roll_deg", p.max_abs_roll_deg);
      get(ij, "max_gap_s", p.max_gap_s);
      get(ij, "rate_limit_factor", p.rate_limit_factor);
      get(ij, "rate_burst_s", p.rate_burst_s);
      get(ij, "log_interval_s", p.log_interval_s);
    }
    if (j.contains("tracker")) {
      const json& t = j["tracker"];
      TrackerOptions& o = c.sessions.defaults.tracker;
      check_keys(t, "tracker",
                 {"estimate_bias", "use_roll", "accel_noise_mps2", "odometer_std_mps", "nis_gate",
                  "max_hypotheses", "tracking_sigma_m", "relocate_radius_m", "window_match", "guard",
                  "guard_particles", "guard_calm_particles", "guard_stops"});
      get(t, "estimate_bias", o.estimate_bias);
      get(t, "use_roll", o.use_roll);
      get(t, "accel_noise_mps2", o.accel_noise_mps2);
      get(t, "odometer_std_mps", o.odometer_std_mps);
      get(t, "nis_gate", o.nis_gate);
      get(t, "max_hypotheses", o.max_hypotheses);
      get(t, "tracking_sigma_m", o.tracking_sigma_m);
      get(t, "relocate_radius_m", o.relocate_radius_m);
      get(t, "window_match", o.window.enabled);
      get(t, "guard", o.guard.enabled);
      get(t, "guard_particles", o.guard.count);
      get(t, "guard_calm_particles", o.guard.calm_count);
      get(t, "guard_stops", o.guard.stops);
    }
  } catch (const std::exception& e) {
    return Error{origin + ": " + e.what()};
  }
  return c;
}

std::string default_config_json() {
  const ServerConfig c;
  const TrackerOptions& t = c.sessions.defaults.tracker;
  const InputPolicy& in = c.sessions.defaults.input;
  json j = {{"map", c.map},
            {"status_interval_s", c.status_interval_s},
            {"server_id", c.server_id},
            {"shard",
             {{"regions", c.shard.regions},
              {"own", c.shard.own},
              {"backup", c.shard.backup},
              {"coordinator", c.shard.coordinator},
              {"prefix", c.shard.prefix},
              {"lease_ttl_s", c.shard.lease_ttl_s},
              {"poll_s", c.shard.poll_s},
              {"request_timeout_s", c.shard.request_timeout_s},
              {"hold_s", c.shard.hold_s},
              {"claim_wait_s", c.shard.claim_wait_s}}},
            {"http",
             {{"enabled", c.http.enabled},
              {"address", c.http.address},
              {"port", c.http.port},
              {"max_connections", c.http.limits.max_connections},
              {"threads", c.http.limits.threads},
              {"idle_timeout_s", c.http.limits.idle_timeout_s},
              {"write_timeout_s", c.http.limits.write_timeout_s},
              {"keep_alive_max_requests", c.http.limits.keep_alive_max_requests},
              {"max_head_bytes", c.http.limits.max_head_bytes}}},
            {"ha",
             {{"enabled", c.ha.enabled},
              {"role", std::string(to_string(c.ha.role))},
              {"priority", c.ha.priority},
              {"heartbeat_interval_s", c.ha.heartbeat_interval_s},
              {"takeover_after_s", c.ha.takeover_after_s},
              {"startup_grace_s", c.ha.startup_grace_s},
              {"replay_depth", c.ha.replay_depth},
              {"replay_margin", c.ha.replay_margin},
              {"replay_window_s", c.ha.replay_window_s}}},
            {"state",
             {{"path", c.state.path},
              {"checkpoint_interval_s", c.state.checkpoint_interval_s},
              {"synchronous", c.state.synchronous},
              {"move_aside_bad_file", c.state.move_aside_bad_file}}},
            {"dds",
             {{"vendor", std::string(to_string(c.transport.vendor))},
              {"domain", c.transport.domain},
              {"history_depth", c.transport.history_depth},
              {"estimate_depth", c.transport.estimate_depth},
              {"control_depth", c.transport.control_depth},
              {"writer_max_instances", c.transport.writer_max_instances},
              {"take_batch", c.transport.take_batch},
              {"receive_coalesce_us", c.transport.receive_coalesce.count()},
              {"security", {{"dir", ""}, {"identity", "server"}}},
              {"lease_duration_s", c.transport.lease_duration_s},
              {"batch", c.transport.batch},
              {"batch_depth", c.transport.batch_depth},
              {"route_answers", c.transport.route_answers}}},
            {"sessions",
             {{"workers", c.sessions.workers},
              {"queue_capacity", c.sessions.queue_capacity},
              {"inactivity_timeout_s", c.sessions.inactivity_timeout_s},
              {"estimate_release_s", c.sessions.estimate_release_s},
              {"open_on_first_sample", c.sessions.open_on_first_sample},
              {"max_sessions", c.sessions.max_sessions},
              {"default_sensor", c.sessions.defaults.sensor_profile},
              {"default_mode", std::string(to_string(c.sessions.defaults.attitude_mode))},
              {"default_rate_hz", c.sessions.defaults.rate_hz}}},
            {"input",
             {{"max_abs_pitch_deg", in.max_abs_pitch_deg},
              {"max_abs_roll_deg", in.max_abs_roll_deg},
              {"max_gap_s", in.max_gap_s},
              {"rate_limit_factor", in.rate_limit_factor},
              {"rate_burst_s", in.rate_burst_s},
              {"log_interval_s", in.log_interval_s}}},
            {"tracker",
             {{"estimate_bias", t.estimate_bias},
              {"use_roll", t.use_roll},
              {"accel_noise_mps2", t.accel_noise_mps2},
              {"odometer_std_mps", t.odometer_std_mps},
              {"nis_gate", t.nis_gate},
              {"max_hypotheses", t.max_hypotheses},
              {"tracking_sigma_m", t.tracking_sigma_m},
              {"relocate_radius_m", t.relocate_radius_m},
              {"window_match", t.window.enabled},
              {"guard", t.guard.enabled},
              {"guard_particles", t.guard.count},
              {"guard_calm_particles", t.guard.calm_count},
              {"guard_stops", t.guard.stops}}}};
  return j.dump(2);
}

}  // namespace terraloc::service
