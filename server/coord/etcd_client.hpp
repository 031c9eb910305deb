// A client of etcd's v3 API through its JSON gateway (POST /v3/... on the
// client URL): leases, prefix reads, and the compare-and-swap transactions
// region ownership is made of. Blocking calls with a bounded timeout; one
// thread per client (not thread-safe). Knows nothing of DDS or sessions.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace httplib {
class Client;
}  // namespace httplib

namespace terraloc::service {

/// One key of a range read (key and value decoded from the gateway's base64).
struct EtcdKv {
  std::string key, value;
  std::int64_t lease = 0;  ///< 0: no lease
  std::int64_t create_revision = 0, mod_revision = 0;
};

/// A lease as granted or kept alive. ttl_s <= 0 from keep_alive(): the lease
/// is gone (expired or revoked): every key under it was deleted.
struct EtcdLease {
  std::int64_t id = 0;
  std::int64_t ttl_s = 0;
};

class EtcdClient {
 public:
  /// `url`: "http://HOST:PORT" (no path; https is not supported). `timeout`
  /// bounds connect, read and write of every call.
  static Result<std::unique_ptr<EtcdClient>> create(const std::string& url, std::chrono::milliseconds timeout);
  ~EtcdClient();
  EtcdClient(const EtcdClient&) = delete;
  EtcdClient& operator=(const EtcdClient&) = delete;

  const std::string& url() const { return url_; }

  Result<EtcdLease> grant(std::int64_t ttl_s);
  /// One keep-alive round trip; ttl_s <= 0: the lease no longer exists.
  Result<EtcdLease> keep_alive(std::int64_t lease);
  Status revoke(std::int64_t lease);

  /// Every key that starts with `prefix`, in key order.
  Result<std::vector<EtcdKv>> range_prefix(const std::string& prefix);

  /// Creates `key` = `value` under `lease` if the key does not exist. True if
  /// created, false if it already existed (then untouched).
  Result<bool> create_if_absent(const std::string& key, const std::string& value, std::int64_t lease);
  /// Atomically: if `key` holds `value` under `lease`, puts `new_value` under
  /// `new_lease` (a hand-over of the key to another holder). True if done.
  Result<bool> swap_if_held(const std::string& key, const std::string& value, std::int64_t lease,
                            const std::string& new_value, std::int64_t new_lease);
  /// Deletes `key` if it holds `value` under `lease`. True if deleted.
  Result<bool> delete_if_held(const std::string& key, const std::string& value, std::int64_t lease);

  /// The gateway's base64 (standard alphabet, padded).
  static std::string base64(const std::string& bytes);
  static std::optional<std::string> unbase64(const std::string& text);

 private:
  EtcdClient(std::string url, std::unique_ptr<httplib::Client> http);
  /// POSTs `body` (JSON) to `path`; the parsed reply, or an error naming the
  /// URL, the call and what went wrong (unreachable, HTTP status, gateway error).
  Result<std::string> post(const std::string& path, const std::string& body);

  std::string url_;
  std::unique_ptr<httplib::Client> http_;
};

}  // namespace terraloc::service
