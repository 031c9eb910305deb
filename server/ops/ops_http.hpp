// The embedded operator HTTP endpoint (cpp-httplib on its own thread):
// /healthz, /readyz, /metrics, /api/*, and the dashboard at /. It only calls
// the source functions it is given; it owns no service state.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>

namespace terraloc::service {

struct OpsHttpOptions {
  bool enabled = true;
  std::string address = "127.0.0.1";  ///< loopback unless configured otherwise
  int port = 8642;                    ///< 0: any free port (see OpsHttpServer::port)

  bool IsValid(std::string* why) const;
};

/// What the endpoints serve; every function is called on the HTTP thread.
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

  /// Binds and starts serving; false with a reason if the address is taken.
  bool start(std::string* why);
  void stop();
  int port() const { return port_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  OpsHttpOptions o_;
  int port_ = 0;
  std::thread thread_;
};

/// The dashboard page (compiled in from server/ops/dashboard.html).
const char* dashboard_html();

}  // namespace terraloc::service
