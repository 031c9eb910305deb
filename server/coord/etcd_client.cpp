// etcd v3 JSON gateway calls (etcd 3.4: /v3/lease/grant, /v3/lease/keepalive,
// /v3/lease/revoke, /v3/kv/range, /v3/kv/txn). int64 fields travel as JSON
// strings, bytes as base64; fields at their default value are omitted.
#include "coord/etcd_client.hpp"

#include <httplib.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <utility>

namespace terraloc::service {

using nlohmann::json;

namespace {

/// http://HOST:PORT[/] with HOST a name or dotted address ([A-Za-z0-9.-]+) or
/// a bracketed IPv6 literal; the port 1 to 5 digits. (No std::regex: GCC 12's
/// <regex> trips -Wmaybe-uninitialized under the sanitizer build.)
std::optional<std::pair<std::string, int>> parse_http_url(std::string_view url) {
  constexpr std::string_view kScheme = "http://";
  if (url.substr(0, kScheme.size()) != kScheme) return std::nullopt;
  url.remove_prefix(kScheme.size());
  if (!url.empty() && url.back() == '/') url.remove_suffix(1);
  const auto colon = url.rfind(':');
  if (colon == std::string_view::npos) return std::nullopt;
  const std::string_view host = url.substr(0, colon), digits = url.substr(colon + 1);
  if (host.empty() || digits.empty() || digits.size() > 5) return std::nullopt;
  for (char c : digits)
    if (c < '0' || c > '9') return std::nullopt;
  const auto ok_name = [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '-';
  };
  const auto ok_v6 = [](char c) {
    return (c >= 'A' && c <= 'F') || (c >= 'a' && c <= 'f') || (c >= '0' && c <= '9') || c == ':';
  };
  if (host.front() == '[') {
    if (host.size() < 3 || host.back() != ']') return std::nullopt;
    for (char c : host.substr(1, host.size() - 2))
      if (!ok_v6(c)) return std::nullopt;
  } else {
    for (char c : host)
      if (!ok_name(c)) return std::nullopt;
  }
  return std::pair{std::string(host), std::stoi(std::string(digits))};
}

std::int64_t int64_of(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return 0;
  const json& v = j[key];
  if (v.is_number_integer()) return v.get<std::int64_t>();
  if (v.is_string()) {
    try {
      return std::stoll(v.get<std::string>());
    } catch (const std::exception&) {
      return 0;
    }
  }
  return 0;
}

json compare_held(const std::string& key, const std::string& value, std::int64_t lease) {
  return json::array({
      {{"key", EtcdClient::base64(key)}, {"target", "VALUE"}, {"result", "EQUAL"}, {"value", EtcdClient::base64(value)}},
      {{"key", EtcdClient::base64(key)}, {"target", "LEASE"}, {"result", "EQUAL"}, {"lease", std::to_string(lease)}},
  });
}

}  // namespace

std::string EtcdClient::base64(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const auto n = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16 |
                   static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8 |
                   static_cast<unsigned char>(bytes[i + 2]);
    for (int k = 3; k >= 0; --k) out.push_back(kAlphabet[(n >> (6 * k)) & 63]);
  }
  if (const std::size_t rest = bytes.size() - i; rest > 0) {
    std::uint32_t n = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (rest == 2) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    out.push_back(kAlphabet[(n >> 18) & 63]);
    out.push_back(kAlphabet[(n >> 12) & 63]);
    out.push_back(rest == 2 ? kAlphabet[(n >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::optional<std::string> EtcdClient::unbase64(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  if (text.size() % 4 != 0) return std::nullopt;
  std::string out;
  for (std::size_t i = 0; i < text.size(); i += 4) {
    std::uint32_t n = 0;
    int pad = 0;
    for (std::size_t k = 0; k < 4; ++k) {
      const char c = text[i + k];
      if (c == '=' && i + 4 == text.size() && k >= 2) {
        pad++;
        n <<= 6;
        continue;
      }
      const int v = value(c);
      if (v < 0 || pad > 0) return std::nullopt;
      n = n << 6 | static_cast<std::uint32_t>(v);
    }
    out.push_back(static_cast<char>((n >> 16) & 255));
    if (pad < 2) out.push_back(static_cast<char>((n >> 8) & 255));
    if (pad < 1) out.push_back(static_cast<char>(n & 255));
  }
  return out;
}

Result<std::unique_ptr<EtcdClient>> EtcdClient::create(const std::string& url, std::chrono::milliseconds timeout) {
  const std::string bad = "coordinator URL '" + url +
                          "' is not http://HOST:PORT (etcd's client URL, e.g. http://127.0.0.1:2379)";
  const auto parsed = parse_http_url(url);
  if (!parsed) return Error{bad};
  const auto& [host, port] = *parsed;
  if (port < 1 || port > 65535) return Error{"coordinator URL '" + url + "': port out of range"};
  auto http = std::make_unique<httplib::Client>(host, port);
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(timeout).count();
  http->set_connection_timeout(us / 1000000, us % 1000000);
  http->set_read_timeout(us / 1000000, us % 1000000);
  http->set_write_timeout(us / 1000000, us % 1000000);
  http->set_keep_alive(true);
  std::string base = url;
  if (!base.empty() && base.back() == '/') base.pop_back();
  return std::unique_ptr<EtcdClient>(new EtcdClient(base, std::move(http)));
}

EtcdClient::EtcdClient(std::string url, std::unique_ptr<httplib::Client> http)
    : url_(std::move(url)), http_(std::move(http)) {}

EtcdClient::~EtcdClient() = default;

Result<std::string> EtcdClient::post(const std::string& path, const std::string& body) {
  const httplib::Result r = http_->Post(path, body, "application/json");
  if (!r) return Error{"etcd " + url_ + path + ": " + httplib::to_string(r.error()) + " failed"};
  if (r->status != 200) {
    std::string why = r->body.substr(0, 200);
    try {
      const json j = json::parse(r->body);
      if (j.contains("message")) why = j["message"].get<std::string>();
      else if (j.contains("error") && j["error"].is_string()) why = j["error"].get<std::string>();
    } catch (const std::exception&) {
    }
    return Error{"etcd " + url_ + path + ": HTTP " + std::to_string(r->status) + ": " + why};
  }
  return r->body;
}

Result<EtcdLease> EtcdClient::grant(std::int64_t ttl_s) {
  auto r = post("/v3/lease/grant", json{{"TTL", std::to_string(ttl_s)}}.dump());
  if (!r) return Error{r.error()};
  try {
    const json j = json::parse(*r);
    if (j.contains("error") && !j["error"].is_null() && j["error"] != "")
      return Error{"etcd " + url_ + " lease grant: " + j["error"].dump()};
    EtcdLease l{int64_of(j, "ID"), int64_of(j, "TTL")};
    if (l.id == 0 || l.ttl_s <= 0) return Error{"etcd " + url_ + " lease grant: no lease in the reply"};
    return l;
  } catch (const std::exception& e) {
    return Error{"etcd " + url_ + " lease grant: bad reply: " + e.what()};
  }
}

Result<EtcdLease> EtcdClient::keep_alive(std::int64_t lease) {
  // A streaming call: one request in the body, one result line back.
  auto r = post("/v3/lease/keepalive", json{{"ID", std::to_string(lease)}}.dump());
  if (!r) return Error{r.error()};
  try {
    const std::string first = r->substr(0, r->find('\n'));
    const json j = json::parse(first);
    if (j.contains("error")) {
      const json& e = j["error"];
      const std::string msg = e.is_object() && e.contains("message") ? e["message"].get<std::string>() : e.dump();
      if (msg.find("lease not found") != std::string::npos) return EtcdLease{lease, 0};
      return Error{"etcd " + url_ + " lease keep-alive: " + msg};
    }
    const json& res = j.contains("result") ? j["result"] : j;
    return EtcdLease{lease, int64_of(res, "TTL")};
  } catch (const std::exception& e) {
    return Error{"etcd " + url_ + " lease keep-alive: bad reply: " + e.what()};
  }
}

Status EtcdClient::revoke(std::int64_t lease) {
  auto r = post("/v3/lease/revoke", json{{"ID", std::to_string(lease)}}.dump());
  if (!r) return Error{r.error()};
  return Status::Ok();
}

Result<std::vector<EtcdKv>> EtcdClient::range_prefix(const std::string& prefix) {
  // range_end: the prefix with its last byte incremented (all keys >= prefix, < end).
  std::string end = prefix;
  while (!end.empty() && static_cast<unsigned char>(end.back()) == 0xff) end.pop_back();
  if (end.empty()) end = std::string(1, '\0');
  else end.back() = static_cast<char>(static_cast<unsigned char>(end.back()) + 1);
  auto r = post("/v3/kv/range", json{{"key", base64(prefix)}, {"range_end", base64(end)}}.dump());
  if (!r) return Error{r.error()};
  try {
    const json j = json::parse(*r);
    std::vector<EtcdKv> out;
    if (!j.contains("kvs")) return out;
    for (const json& kv : j["kvs"]) {
      EtcdKv e;
      auto key = unbase64(kv.value("key", ""));
      auto value = unbase64(kv.value("value", ""));
      if (!key || !value) return Error{"etcd " + url_ + " range: a key or value is not base64"};
      e.key = std::move(*key);
      e.value = std::move(*value);
      e.lease = int64_of(kv, "lease");
      e.create_revision = int64_of(kv, "create_revision");
      e.mod_revision = int64_of(kv, "mod_revision");
      out.push_back(std::move(e));
    }
    return out;
  } catch (const std::exception& e) {
    return Error{"etcd " + url_ + " range: bad reply: " + e.what()};
  }
}

namespace {

Result<bool> succeeded(const Result<std::string>& r, const std::string& what) {
  if (!r) return Error{r.error()};
  try {
    const json j = json::parse(*r);
    return j.value("succeeded", false);
  } catch (const std::exception& e) {
    return Error{what + ": bad reply: " + e.what()};
  }
}

}  // namespace

Result<bool> EtcdClient::create_if_absent(const std::string& key, const std::string& value, std::int64_t lease) {
  const json txn = {
      {"compare", json::array({{{"key", base64(key)}, {"target", "CREATE"}, {"result", "EQUAL"}, {"create_revision", "0"}}})},
      {"success",
       json::array({{{"request_put", {{"key", base64(key)}, {"value", base64(value)}, {"lease", std::to_string(lease)}}}}})},
  };
  return succeeded(post("/v3/kv/txn", txn.dump()), "etcd " + url_ + " txn (create " + key + ")");
}

Result<bool> EtcdClient::swap_if_held(const std::string& key, const std::string& value, std::int64_t lease,
                                      const std::string& new_value, std::int64_t new_lease) {
  const json txn = {
      {"compare", compare_held(key, value, lease)},
      {"success", json::array({{{"request_put",
                                 {{"key", base64(key)}, {"value", base64(new_value)}, {"lease", std::to_string(new_lease)}}}}})},
  };
  return succeeded(post("/v3/kv/txn", txn.dump()), "etcd " + url_ + " txn (hand over " + key + ")");
}

Result<bool> EtcdClient::delete_if_held(const std::string& key, const std::string& value, std::int64_t lease) {
  const json txn = {
      {"compare", compare_held(key, value, lease)},
      {"success", json::array({{{"request_delete_range", {{"key", base64(key)}}}}})},
  };
  return succeeded(post("/v3/kv/txn", txn.dump()), "etcd " + url_ + " txn (delete " + key + ")");
}

}  // namespace terraloc::service
