// Implementation of the operator HTTP endpoint on cpp-httplib.
#include "ops/ops_http.hpp"

#include <httplib.h>

namespace terraloc::service {

bool OpsHttpOptions::IsValid(std::string* why) const {
  if (port < 0 || port > 65535) {
    if (why) *why = "http port must be in [0, 65535]";
    return false;
  }
  if (enabled && address.empty()) {
    if (why) *why = "http address must not be empty";
    return false;
  }
  return true;
}

struct OpsHttpServer::Impl {
  httplib::Server http;
  OpsSources src;
};

OpsHttpServer::OpsHttpServer(OpsHttpOptions opts, OpsSources sources)
    : impl_(std::make_unique<Impl>()), o_(std::move(opts)) {
  impl_->src = std::move(sources);
  auto& h = impl_->http;
  Impl* im = impl_.get();
  h.Get("/healthz",
        [](const httplib::Request&, httplib::Response& res) { res.set_content("ok\n", "text/plain"); });
  h.Get("/readyz", [im](const httplib::Request&, httplib::Response& res) {
    const bool ready = im->src.ready && im->src.ready();
    res.status = ready ? 200 : 503;
    res.set_content(ready ? "ready\n" : "not ready\n", "text/plain");
  });
  h.Get("/metrics", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->src.metrics_text(), "text/plain; version=0.0.4; charset=utf-8");
  });
  h.Get("/api/sessions", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->src.sessions_json(), "application/json");
  });
  h.Get(R"(/api/sessions/([^/]+))", [im](const httplib::Request& req, httplib::Response& res) {
    auto j = im->src.session_json(req.matches[1]);
    if (!j) {
      res.status = 404;
      res.set_content(R"({"error":"unknown vehicle"})", "application/json");
      return;
    }
    res.set_content(*j, "application/json");
  });
  h.Get("/api/map", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->src.map_json(), "application/json");
  });
  h.Get("/api/server", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->src.server_json(), "application/json");
  });
  h.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard_html(), "text/html; charset=utf-8");
  });
}

OpsHttpServer::~OpsHttpServer() { stop(); }

bool OpsHttpServer::start(std::string* why) {
  auto& h = impl_->http;
  port_ =
      o_.port == 0 ? h.bind_to_any_port(o_.address) : (h.bind_to_port(o_.address, o_.port) ? o_.port : -1);
  if (port_ <= 0) {
    if (why) *why = "cannot bind " + o_.address + ":" + std::to_string(o_.port);
    return false;
  }
  thread_ = std::thread([this] { impl_->http.listen_after_bind(); });
  return true;
}

void OpsHttpServer::stop() {
  if (thread_.joinable()) {
    impl_->http.stop();
    thread_.join();
  }
}

}  // namespace terraloc::service
