// The operator HTTP endpoint over loopback: idle, slow and numerous
// connections do not starve it; methods and session ids it cannot serve get
// the right status. Every loop is bounded in count and time.
#include "ops/ops_http.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <thread>
#include <vector>

namespace terraloc::service {
namespace {

using Clock = std::chrono::steady_clock;

OpsSources sources() {
  OpsSources s;
  s.ready = [] { return true; };
  s.metrics_text = [] { return std::string("terraloc_up 1\n"); };
  s.sessions_json = [] { return std::string(R"({"count":1,"sessions":[{"vehicle_id":"a/b"}]})"); };
  s.session_json = [](const std::string& id) -> std::optional<std::string> {
    if (id == "a/b") return std::string(R"({"vehicle_id":"a/b"})");
    return std::nullopt;
  };
  s.map_json = [] { return std::string("{}"); };
  s.server_json = [] { return std::string("{}"); };
  return s;
}

struct Endpoint {
  OpsHttpServer server;
  explicit Endpoint(HttpConnectionLimits lim = {}) : server(options(lim), sources()) {
    const Status st = server.start();
    EXPECT_TRUE(st) << st.error();
  }
  static OpsHttpOptions options(HttpConnectionLimits lim) {
    OpsHttpOptions o;
    o.port = 0;
    o.limits = lim;
    return o;
  }
  httplib::Client client(int timeout_s = 10) const {
    httplib::Client c("127.0.0.1", server.port());
    c.set_connection_timeout(timeout_s);
    c.set_read_timeout(timeout_s);
    return c;
  }
};

/// A TCP connection to the endpoint that sends nothing (closed on destruction).
struct IdleSocket {
  int fd = -1;
  explicit IdleSocket(int port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd);
      fd = -1;
    }
  }
  ~IdleSocket() {
    if (fd >= 0) ::close(fd);
  }
  IdleSocket(const IdleSocket&) = delete;
  IdleSocket(IdleSocket&& o) noexcept : fd(o.fd) { o.fd = -1; }
  /// True when the server closed it within `limit` (EOF or reset).
  bool closed_within(std::chrono::milliseconds limit) const {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(limit.count())) <= 0) return false;
    char b;
    return ::recv(fd, &b, 1, 0) <= 0;
  }
};

double healthz_seconds(const Endpoint& e) {
  auto c = e.client(30);
  const auto t0 = Clock::now();
  auto r = c.Get("/healthz");
  const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_TRUE(r);
  if (r) {
    EXPECT_EQ(r->status, 200);
  }
  return dt;
}

// 64 and 200 connections that send nothing: /healthz still answers at once
// (before: 8 workers each held 5 s per idle socket, 40 s and more).
TEST(OpsHttp, IdleConnectionsDoNotDelayHealthz) {
  Endpoint e;
  for (const std::size_t n : {64u, 200u}) {
    std::vector<IdleSocket> idle;
    for (std::size_t i = 0; i < n; ++i) idle.emplace_back(e.server.port());
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // all accepted
    const double dt = healthz_seconds(e);
    EXPECT_LT(dt, 10.0) << n << " idle connections";
    std::printf("%zu idle connections: /healthz in %.3f s\n", n, dt);
  }
}

// Partial request heads (slowloris) hold no worker either.
TEST(OpsHttp, SlowRequestHeadsDoNotHoldWorkers) {
  HttpConnectionLimits lim;
  lim.threads = 1;
  Endpoint e(lim);
  std::vector<IdleSocket> slow;
  for (int i = 0; i < 20; ++i) {
    slow.emplace_back(e.server.port());
    ASSERT_GE(slow.back().fd, 0);
    ASSERT_EQ(::send(slow.back().fd, "GET /heal", 9, MSG_NOSIGNAL), 9);
  }
  EXPECT_LT(healthz_seconds(e), 10.0);
}

HttpConnectionLimits eight_places(double idle_timeout_s) {
  HttpConnectionLimits lim;
  lim.max_connections = 8;
  lim.idle_timeout_s = idle_timeout_s;
  return lim;
}

std::vector<IdleSocket> idle_sockets(const Endpoint& e, int n) {
  std::vector<IdleSocket> socks;
  for (int i = 0; i < n; ++i) socks.emplace_back(e.server.port());
  return socks;
}

// Beyond max_connections: closed at accept and counted. Which 8 of the 20
// are kept depends on accept order, not on the index: count closed sockets
// over all 20, and give the kept ones an idle timeout no scheduling delay
// reaches (one that fired while the 20 connect would free a place early).
TEST(OpsHttp, ExcessConnectionsAreClosedAtAccept) {
  Endpoint e(eight_places(600.0));
  std::vector<IdleSocket> socks = idle_sockets(e, 20);
  std::vector<bool> closed(socks.size(), false);
  std::size_t n_closed = 0;
  for (const auto deadline = Clock::now() + std::chrono::seconds(60); n_closed < 12 && Clock::now() < deadline;)
    for (std::size_t i = 0; i < socks.size(); ++i)
      if (!closed[i] && socks[i].closed_within(std::chrono::milliseconds(50))) closed[i] = true, ++n_closed;
  EXPECT_EQ(n_closed, 12u);
  // The kept 8 stay open (a short look: they would only close by a bug).
  for (std::size_t i = 0; i < socks.size(); ++i)
    if (!closed[i]) {
      EXPECT_FALSE(socks[i].closed_within(std::chrono::milliseconds(20))) << "socket " << i;
    }
  EXPECT_EQ(e.server.stats().refused, 12u);
  EXPECT_EQ(e.server.stats().open, 8u);
  EXPECT_EQ(e.server.stats().timed_out, 0u);
  auto m = e.client().Get("/metrics");
  // The 8 places are taken: /metrics is refused too until one frees.
  EXPECT_FALSE(m);
  socks.clear();  // the server sees EOF on all
  std::size_t open = 8;
  for (const auto deadline = Clock::now() + std::chrono::seconds(60); open > 0 && Clock::now() < deadline;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    open = e.server.stats().open;
  }
  EXPECT_EQ(open, 0u);
  m = e.client().Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_NE(m->body.find("terraloc_http_connections_refused_total 13\n"), std::string::npos) << m->body;
}

// An idle connection is closed after idle_timeout_s and counted, and frees
// its place: with all 8 places idle, /healthz answers once they time out.
TEST(OpsHttp, IdleConnectionsTimeOutAndFreeTheirPlace) {
  Endpoint e(eight_places(1.0));
  std::vector<IdleSocket> socks = idle_sockets(e, 8);
  std::size_t timed_out = 0;
  for (auto& s : socks) timed_out += s.closed_within(std::chrono::milliseconds(60000));
  EXPECT_EQ(timed_out, 8u);
  EXPECT_EQ(e.server.stats().timed_out, 8u);
  EXPECT_EQ(e.server.stats().refused, 0u);
  EXPECT_LT(healthz_seconds(e), 10.0);
}

TEST(OpsHttp, OversizedRequestHeadGets431) {
  Endpoint e;
  auto c = e.client();
  auto r = c.Get("/healthz", {{"X-Pad", std::string(20000, 'p')}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 431);
  EXPECT_EQ(e.server.stats().oversized, 1u);
}

TEST(OpsHttp, KeepAliveServesSeveralRequestsOnOneConnection) {
  Endpoint e;
  auto c = e.client();
  c.set_keep_alive(true);
  for (int i = 0; i < 5; ++i) {
    auto r = c.Get("/healthz");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->body, "ok\n");
  }
  EXPECT_EQ(e.server.stats().accepted, 1u);
}

// Other methods on a GET endpoint: 405 with Allow, not 404; unknown paths 404.
TEST(OpsHttp, OtherMethodsGet405WithAllow) {
  Endpoint e;
  auto c = e.client();
  auto post = c.Post("/healthz", "x", "text/plain");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);
  EXPECT_EQ(post->get_header_value("Allow"), "GET, HEAD");
  auto put = c.Put("/api/sessions", "{}", "application/json");
  ASSERT_TRUE(put);
  EXPECT_EQ(put->status, 405);
  auto del = c.Delete("/api/sessions/a%2Fb");
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 405);
  auto nowhere = c.Post("/no/such/path", "x", "text/plain");
  ASSERT_TRUE(nowhere);
  EXPECT_EQ(nowhere->status, 404);
  auto head = c.Head("/healthz");
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
}

// An id with '/' is reachable percent-encoded (as the dashboard's
// encodeURIComponent sends it); an unknown one is 404.
TEST(OpsHttp, SessionIdWithSlashIsReachableEncoded) {
  Endpoint e;
  auto c = e.client();
  auto r = c.Get("/api/sessions/a%2Fb");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, R"({"vehicle_id":"a/b"})");
  auto missing = c.Get("/api/sessions/a%2Fc");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
}

TEST(OpsHttp, LimitsAreValidated) {
  OpsHttpOptions o;
  std::string why;
  o.limits.max_connections = 0;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("http.max_connections"), std::string::npos);
  o.limits = {};
  o.limits.idle_timeout_s = NAN;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("http.idle_timeout_s"), std::string::npos);
}

}  // namespace
}  // namespace terraloc::service
