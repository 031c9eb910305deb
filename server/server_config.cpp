// Parsing of the server configuration: YAML (yaml-cpp) or JSON (nlohmann),
// both read into one JSON tree and validated by the same code.
#include "server_config.hpp"

#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <utility>
#include <sstream>
#include <yaml-cpp/yaml.h>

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
    throw std::runtime_error("key '" + std::string(key) + "' has the wrong type (" + j.at(key).type_name() + ")");
  }
}

/// YAML scalars become booleans, integers, floats or strings, like JSON's.
json yaml_to_json(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: {
      json o = json::object();
      for (const auto& kv : n) o[kv.first.as<std::string>()] = yaml_to_json(kv.second);
      return o;
    }
    case YAML::NodeType::Sequence: {
      json a = json::array();
      for (const auto& e : n) a.push_back(yaml_to_json(e));
      return a;
    }
    case YAML::NodeType::Scalar: {
      const std::string v = n.Scalar();
      if (n.Tag() == "!") return v;  // quoted: always a string
      if (v == "true" || v == "false") return v == "true";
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

}  // namespace

bool ServerConfig::IsValid(std::string* why) const {
  if (map.empty()) {
    if (why) *why = "map must be 'builtin' or a file";
    return false;
  }
  std::string w;
  if (!transport.IsValid(&w)) {
    if (why) *why = "dds: " + w;
    return false;
  }
  if (!sessions.IsValid(&w)) {
    if (why) *why = "sessions: " + w;
    return false;
  }
  if (!http.IsValid(&w)) {
    if (why) *why = "http: " + w;
    return false;
  }
  return true;
}

Result<ServerConfig> load_server_config(const std::string& path, ServerConfig base) {
  std::ifstream in(path);
  if (!in) return Error{"config '" + path + "': cannot open"};
  std::stringstream text;
  text << in.rdbuf();
  return parse_server_config(text.str(), has_yaml_extension(path) ? ConfigFormat::kYaml : ConfigFormat::kJson,
                             std::move(base), "config '" + path + "'");
}

Result<ServerConfig> parse_server_config(const std::string& text, ConfigFormat format, ServerConfig c,
                                         const std::string& origin) {
  try {
    json j;
    if (format == ConfigFormat::kYaml) {
      try {
        j = yaml_to_json(YAML::Load(text));
      } catch (const YAML::Exception& e) {
        return Error{origin + ": not valid YAML: " + e.what()};
      }
    } else {
      j = json::parse(text);
    }
    check_keys(j, "", {"map", "dds", "sessions", "tracker", "status_interval_s", "http", "server_id"});
    get(j, "map", c.map);
    get(j, "server_id", c.server_id);
    if (j.contains("http")) {
      const json& h = j["http"];
      check_keys(h, "http", {"enabled", "address", "port"});
      get(h, "enabled", c.http.enabled);
      get(h, "address", c.http.address);
      get(h, "port", c.http.port);
    }
    get(j, "status_interval_s", c.status_interval_s);
    if (j.contains("dds")) {
      const json& d = j["dds"];
      check_keys(
          d, "dds",
          {"vendor", "domain", "history_depth", "control_depth", "writer_max_instances", "take_batch"});
      if (d.contains("vendor")) {
        std::string name;
        get(d, "vendor", name);
        const auto v = parse_vendor(name);
        if (!v) return Error{origin + ": dds.vendor must be cyclone or fastdds"};
        c.transport.vendor = *v;
      }
      get(d, "domain", c.transport.domain);
      get(d, "history_depth", c.transport.history_depth);
      get(d, "control_depth", c.transport.control_depth);
      get(d, "writer_max_instances", c.transport.writer_max_instances);
      get(d, "take_batch", c.transport.take_batch);
    }
    if (j.contains("sessions")) {
      const json& s = j["sessions"];
      check_keys(s, "sessions",
                 {"workers", "queue_capacity", "inactivity_timeout_s", "open_on_first_sample",
                  "default_sensor", "default_mode", "default_rate_hz"});
      get(s, "workers", c.sessions.workers);
      get(s, "queue_capacity", c.sessions.queue_capacity);
      get(s, "inactivity_timeout_s", c.sessions.inactivity_timeout_s);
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
    if (j.contains("tracker")) {
      const json& t = j["tracker"];
      TrackerOptions& o = c.sessions.defaults.tracker;
      check_keys(t, "tracker",
                 {"estimate_bias", "use_roll", "accel_noise_mps2", "odometer_std_mps", "nis_gate",
                  "max_hypotheses", "tracking_sigma_m", "relocate_radius_m"});
      get(t, "estimate_bias", o.estimate_bias);
      get(t, "use_roll", o.use_roll);
      get(t, "accel_noise_mps2", o.accel_noise_mps2);
      get(t, "odometer_std_mps", o.odometer_std_mps);
      get(t, "nis_gate", o.nis_gate);
      get(t, "max_hypotheses", o.max_hypotheses);
      get(t, "tracking_sigma_m", o.tracking_sigma_m);
      get(t, "relocate_radius_m", o.relocate_radius_m);
    }
  } catch (const std::exception& e) {
    return Error{origin + ": " + e.what()};
  }
  return c;
}

std::string default_config_json() {
  const ServerConfig c;
  const TrackerOptions& t = c.sessions.defaults.tracker;
  json j = {{"map", c.map},
            {"status_interval_s", c.status_interval_s},
            {"server_id", c.server_id},
            {"http", {{"enabled", c.http.enabled}, {"address", c.http.address}, {"port", c.http.port}}},
            {"dds",
             {{"vendor", std::string(to_string(c.transport.vendor))},
              {"domain", c.transport.domain},
              {"history_depth", c.transport.history_depth},
              {"control_depth", c.transport.control_depth},
              {"writer_max_instances", c.transport.writer_max_instances},
              {"take_batch", c.transport.take_batch}}},
            {"sessions",
             {{"workers", c.sessions.workers},
              {"queue_capacity", c.sessions.queue_capacity},
              {"inactivity_timeout_s", c.sessions.inactivity_timeout_s},
              {"open_on_first_sample", c.sessions.open_on_first_sample},
              {"default_sensor", c.sessions.defaults.sensor_profile},
              {"default_mode", std::string(to_string(c.sessions.defaults.attitude_mode))},
              {"default_rate_hz", c.sessions.defaults.rate_hz}}},
            {"tracker",
             {{"estimate_bias", t.estimate_bias},
              {"use_roll", t.use_roll},
              {"accel_noise_mps2", t.accel_noise_mps2},
              {"odometer_std_mps", t.odometer_std_mps},
              {"nis_gate", t.nis_gate},
              {"max_hypotheses", t.max_hypotheses},
              {"tracking_sigma_m", t.tracking_sigma_m},
              {"relocate_radius_m", t.relocate_radius_m}}}};
  return j.dump(2);
}

}  // namespace terraloc::service
