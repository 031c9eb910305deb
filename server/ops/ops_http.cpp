// Implementation of the operator HTTP endpoint: cpp-httplib routes, served
// through HttpConnections (limits on connections, timeouts, workers).
#include "ops/ops_http.hpp"

#include <array>
#include <string_view>

#include "ops/http_connections.hpp"

namespace terraloc::service {
namespace {

/// Every route; all are read-only (GET and HEAD). Session ids may hold any
/// byte, '/' included: the path is matched after percent-decoding, so
/// /api/sessions/a%2Fb is the session "a/b".
constexpr std::array<const char*, 8> kRoutes = {"/healthz",     "/readyz",  "/metrics",    "/api/sessions",
                                                "/api/sessions/(.+)", "/api/map", "/api/server", "/"};
constexpr std::string_view kSessionPrefix = "/api/sessions/";

/// A path one of kRoutes serves (matched as strings: the session route is the
/// only pattern, a non-empty remainder after its prefix).
bool known_route(const std::string& path) {
  if (path.size() > kSessionPrefix.size() && path.compare(0, kSessionPrefix.size(), kSessionPrefix) == 0) return true;
  for (const char* r : kRoutes)
    if (path == r) return true;
  return false;
}

std::string counter(const char* name, const char* help, std::uint64_t v) {
  return std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " counter\n" + name + " " +
         std::to_string(v) + "\n";
}

}  // namespace

Status OpsHttpOptions::IsValid() const {
  if (port < 0 || port > 65535) {
    return Error{"http port must be in [0, 65535]"};
  }
  if (enabled && address.empty()) {
    return Error{"http address must not be empty"};
  }
  return limits.IsValid();
}

struct OpsHttpServer::Impl {
  HttpRouter http;
  OpsSources src;
  std::unique_ptr<HttpConnections> connections;

  /// Text for /metrics: the service's and this endpoint's own counters.
  std::string metrics() const {
    std::string t = src.metrics_text();
    const HttpConnectionStats st = connections ? connections->stats() : HttpConnectionStats{};
    t += counter("terraloc_http_connections_refused_total",
                 "Operator HTTP connections closed at accept (http.max_connections open)", st.refused);
    t += counter("terraloc_http_connections_timed_out_total",
                 "Operator HTTP connections closed without a complete request within http.idle_timeout_s",
                 st.timed_out);
    t += counter("terraloc_http_requests_oversized_total",
                 "Operator HTTP requests whose head exceeded the limit (431)", st.oversized);
    t += "# HELP terraloc_http_connections_open Operator HTTP connections open now\n"
         "# TYPE terraloc_http_connections_open gauge\nterraloc_http_connections_open " +
         std::to_string(st.open) + "\n";
    return t;
  }
};

OpsHttpServer::OpsHttpServer(OpsHttpOptions opts, OpsSources sources)
    : impl_(std::make_unique<Impl>()), o_(std::move(opts)) {
  impl_->src = std::move(sources);
  auto& h = impl_->http;
  Impl* im = impl_.get();
  h.set_payload_max_length(64 * 1024);  // no route takes a body
  // Methods other than GET/HEAD: 405 with Allow on a known path, 404 elsewhere;
  // the body is never read, so the connection closes after the answer.
  h.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
    if (req.method == "GET" || req.method == "HEAD") return httplib::Server::HandlerResponse::Unhandled;
    HttpConnections::close_after_response();
    if (known_route(req.path)) {
      res.status = 405;
      res.set_header("Allow", "GET, HEAD");
      res.set_content("method " + req.method + " not allowed here (GET, HEAD)\n", "text/plain");
    } else {
      res.status = 404;
      res.set_content("not found\n", "text/plain");
    }
    return httplib::Server::HandlerResponse::Handled;
  });
  h.Get("/healthz",
        [](const httplib::Request&, httplib::Response& res) { res.set_content("ok\n", "text/plain"); });
  h.Get("/readyz", [im](const httplib::Request&, httplib::Response& res) {
    const bool ready = im->src.ready && im->src.ready();
    res.status = ready ? 200 : 503;
    res.set_content(ready ? "ready\n" : "not ready\n", "text/plain");
  });
  h.Get("/metrics", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->metrics(), "text/plain; version=0.0.4; charset=utf-8");
  });
  h.Get("/api/sessions", [im](const httplib::Request&, httplib::Response& res) {
    res.set_content(im->src.sessions_json(), "application/json");
  });
  h.Get(kRoutes[4], [im](const httplib::Request& req, httplib::Response& res) {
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

Status OpsHttpServer::start() {
  impl_->connections = std::make_unique<HttpConnections>(impl_->http, o_.limits);
  Result<int> bound = impl_->connections->start(o_.address, o_.port);
  if (!bound) {
    port_ = -1;
    impl_->connections.reset();
    return Error{bound.error()};
  }
  port_ = *bound;
  return Status::Ok();
}

void OpsHttpServer::stop() {
  if (impl_->connections) impl_->connections->stop();
}

HttpConnectionStats OpsHttpServer::stats() const {
  return impl_->connections ? impl_->connections->stats() : HttpConnectionStats{};
}

}  // namespace terraloc::service
