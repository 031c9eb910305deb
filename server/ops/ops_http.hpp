// The embedded operator HTTP endpoint (cpp-httplib routing, connections on
// threads of its own, http_connections.hpp): /healthz, /readyz, /metrics,
// /api/*, and the dashboard at /. It only calls the source functions it is
// given; it owns no service state.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/status.hpp"

namespace terraloc::service {

/// Limits of the operator HTTP connections, so that idle, slow or numerous
/// clients cannot starve the endpoint (docs/OPERATIONS.md, "Operator HTTP").
struct HttpConnectionLimits {
  std::size_t max_connections = 256;   ///< open at once; beyond: closed at accept, counted
  std::size_t threads = 4;             ///< workers answering complete requests
  double idle_timeout_s = 5.0;         ///< wait for a complete request head (first and keep-alive)
  double write_timeout_s = 5.0;        ///< to write one response (a client that does not read)
  std::size_t keep_alive_max_requests = 100;  ///< requests on one connection before it is closed
  std::size_t max_head_bytes = 16384;  ///< request line + headers; beyond: 431 and close

  Status IsValid() const;
};

/// Counters since start (all monotonic except `open`).
struct HttpConnectionStats {
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;     ///< closed at accept: max_connections open
  std::uint64_t timed_out = 0;   ///< closed: no complete request head within idle_timeout_s
  std::uint64_t oversized = 0;   ///< closed: request head beyond max_head_bytes (431)
  std::uint64_t requests = 0;
  std::uint64_t open = 0;
};

struct OpsHttpOptions {
  bool enabled = true;
  std::string address = "127.0.0.1";  ///< loopback unless configured otherwise
  int port = 8642;                    ///< 0: any free port (see OpsHttpServer::port)
  HttpConnectionLimits limits;

  Status IsValid() const;
};

/// What the endpoints serve; every function is called on an HTTP worker thread.
struct OpsSources {
  std::function<bool()> ready;
  std::function<std::string()> metrics_text;
  std::function<std::string()> sessions_json;
  std::function<std::optional<std::string>(const std::string&)> session_json;
  std::function<std::string()> map_json;
  std::function<std::string()> server_json;
};

class OpsHttpServer {
 public:
  OpsHttpServer(OpsHttpOptions opts, OpsSources sources);
  ~OpsHttpServer();
  OpsHttpServer(const OpsHttpServer&) = delete;
  OpsHttpServer& operator=(const OpsHttpServer&) = delete;

  /// Binds and starts serving; the reason if it cannot (the address is taken).
  Status start();
  void stop();
  int port() const { return port_; }
  HttpConnectionStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  OpsHttpOptions o_;
  int port_ = 0;
};

/// The dashboard page (compiled in from server/ops/dashboard.html).
const char* dashboard_html();

}  // namespace terraloc::service
