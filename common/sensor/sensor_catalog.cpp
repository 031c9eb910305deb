// JSON catalog of sensor profiles (nlohmann-json).
#include "sensor/sensor_catalog.hpp"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/text_file.hpp"

extern const unsigned char terraloc_sensors_json[];
extern const std::size_t terraloc_sensors_json_size;

namespace terraloc {
namespace {

std::string normalize(std::string_view s) {
  std::string out;
  for (char c : s) {
    if (c == ' ' || c == '-' || c == '_') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

}  // namespace

Result<SensorCatalog> SensorCatalog::parse(std::string_view text, std::string_view origin) {
  using nlohmann::json;
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e3081
    return Error{std::string(origin) + ": not valid JSON: " + e.what()};
  }
  if (!doc.is_object() || !doc.contains("sensors") || !doc["sensors"].is_array())
    return Error{std::string(origin) + ": expected an object with a \"sensors\" array"};
  SensorCatalog cat;
  std::size_t i = 0;
  for (const auto& e : doc["sensors"]) {
    const std::string where = std::string(origin) + ": sensors[" + std::to_string(i++) + "]";
    if (!e.is_object()) return Error{where + ": expected an object"};
    auto num = [&](const char* key, bool required, double fallback) -> Result<double> {
      if (!e.contains(key) || e[key].is_null()) {
        if (required) return Error{where + ": missing field \"" + key + "\""};
        return fallback;
      }
      if (!e[key].is_number()) return Error{where + ": field \"" + key + "\" must be a number"};
      return e[key].get<double>();
    };
    SensorProfile p;
    if (!e.contains("name") || !e["name"].is_string() || e["name"].get<std::string>().empty())
      return Error{where + ": missing or empty string field \"name\""};
    p.name = e["name"].get<std::string>();
    for (auto [key, out] : {std::pair{"grade", &p.grade}, std::pair{"source", &p.source}}) {
      if (!e.contains(key) || e[key].is_null()) continue;
      if (!e[key].is_string()) return Error{where + ": field \"" + key + "\" must be a string"};
      *out = e[key].get<std::string>();
    }
    auto n = num("N", true, 0), b = num("B", true, 0), tc = num("Tc", false, 200.0),
         k = num("K", false, 0.0);
    for (auto* r : {&n, &b, &tc, &k})
      if (!*r) return Error{r->error()};
    p.gyro = {*n, *b, *tc, *k, 0.0};
    if (const Status st = p.gyro.IsValid(); !st) return Error{where + " (" + p.name + "): " + st.error()};
    if (e.contains("price_usd") && !e["price_usd"].is_null()) {
      if (!e["price_usd"].is_number() || !(e["price_usd"].get<double>() > 0 && e["price_usd"].get<double>() <= 1e9))
        return Error{where + ": \"price_usd\" must be a number in (0, 1e9] or null"};
      p.price_usd = e["price_usd"].get<double>();
    }
    if (e.contains("assumed")) {
      if (!e["assumed"].is_array()) return Error{where + ": \"assumed\" must be an array of field names"};
      for (const auto& a : e["assumed"]) {
        if (!a.is_string()) return Error{where + ": \"assumed\" must be an array of field names"};
        p.assumed.push_back(a.get<std::string>());
      }
    }
    cat.merge_one(std::move(p));
  }
  return cat;
}

void SensorCatalog::merge_one(SensorProfile p) {
  const std::string key = normalize(p.name);
  auto it = std::find_if(profiles_.begin(), profiles_.end(),
                         [&](const SensorProfile& q) { return normalize(q.name) == key; });
  if (it != profiles_.end()) *it = std::move(p);
  else profiles_.push_back(std::move(p));
}

Result<SensorCatalog> SensorCatalog::load_file(const std::string& path) {
  auto in = io::open_regular_file(path, kMaxCatalogBytes);
  if (!in) return Error{in.error() + " (sensor catalog)"};
  std::stringstream ss;
  ss << in->rdbuf();
  std::string text = std::move(ss).str();
  if (text.size() > kMaxCatalogBytes)  // grew after the check
    return Error{path + ": sensor catalog beyond the " + std::to_string(kMaxCatalogBytes) + "-byte limit"};
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // UTF-8 byte-order mark
  return parse(text, path);
}

const SensorCatalog& SensorCatalog::builtin() {
  static const SensorCatalog cat = [] {
    auto r = parse(std::string_view(reinterpret_cast<const char*>(terraloc_sensors_json),
                                    terraloc_sensors_json_size),
                   "builtin sensors.json");
    return r ? std::move(r).value() : SensorCatalog{};
  }();
  return cat;
}

void SensorCatalog::merge(const SensorCatalog& other) {
  for (const auto& p : other.profiles_) merge_one(p);
}

const SensorProfile* SensorCatalog::find(std::string_view name) const {
  const std::string key = normalize(name);
  for (const auto& p : profiles_)
    if (normalize(p.name) == key) return &p;
  return nullptr;
}

std::string SensorCatalog::names() const {
  std::string s;
  for (const auto& p : profiles_) s += (s.empty() ? "" : ", ") + p.name;
  return s;
}

}  // namespace terraloc
