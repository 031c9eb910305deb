// Answer routing's fallback through real DDS in one process (loopback): a
// client that does not read its answer partition (route_answers off) gets
// its vehicle's answers through the default partition once the server has
// seen, in that participant's discovered readers, that none reads it —
// after the 5 s route wait, well before the 60 s limit that holds answers
// for a participant whose readers are not known yet. A routing client of
// the same server gets them through its partition within a few seconds.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "wire/endpoints.hpp"

namespace terraloc::wire {
namespace {

using Clock = std::chrono::steady_clock;

class RouteFallback : public ::testing::TestWithParam<DdsVendor> {};

/// Seconds until the first answer for `vehicle` reached a client of the
/// server's vendor with route_answers = `routes` (negative: none within `limit`).
double first_answer_s(DdsVendor vendor, std::uint32_t domain, bool routes, const std::string& vehicle,
                      std::chrono::seconds limit) {
  TransportOptions so;
  so.vendor = vendor;
  so.role = TransportRole::kServer;
  so.domain = domain;
  so.route_answers = true;
  auto server = make_server_endpoint(so);
  std::mutex mu;
  std::condition_variable cv;
  bool heard = false, got = false;
  server->set_sample_handler([&](std::vector<SampleMsg>& b) {
    std::lock_guard l(mu);
    for (const SampleMsg& m : b) heard = heard || m.vehicle_id == vehicle;
    cv.notify_all();
  });
  if (!server->start()) return -2;
  TransportOptions co = so;
  co.role = TransportRole::kClient;
  co.route_answers = routes;
  auto client = make_vehicle_endpoint(co);
  client->set_estimate_handler([&](std::vector<EstimateMsg>& b) {
    std::lock_guard l(mu);
    for (const EstimateMsg& e : b) got = got || e.vehicle_id == vehicle;
    cv.notify_all();
  });
  if (!client->start() || !client->wait_matched(std::chrono::seconds(20))) return -3;
  // A sample first: its participant routes the vehicle on the server (an
  // answer written before the server has heard the vehicle has no route).
  SampleMsg m;
  m.vehicle_id = vehicle;
  for (int i = 0; i < 100; ++i) {
    client->publish(m);
    client->flush();
    std::unique_lock l(mu);
    if (cv.wait_for(l, std::chrono::milliseconds(100), [&] { return heard; })) break;
  }
  {
    std::lock_guard l(mu);
    if (!heard) return -4;
  }
  const auto t0 = Clock::now();
  double at = -1;
  for (std::uint64_t k = 0; Clock::now() - t0 < limit; ++k) {
    EstimateMsg e;
    e.vehicle_id = vehicle;
    e.seq = k;
    server->publish(e);
    server->flush();
    std::unique_lock l(mu);
    if (cv.wait_for(l, std::chrono::milliseconds(100), [&] { return got; })) {
      at = std::chrono::duration<double>(Clock::now() - t0).count();
      break;
    }
  }
  client->stop();
  server->stop();
  return at;
}

TEST_P(RouteFallback, AClientThatDoesNotRouteGetsItsAnswersAfterTheRouteWaitNotTheLimit) {
  const std::uint32_t domain = GetParam() == DdsVendor::kCyclone ? 212 : 213;
  const double routed = first_answer_s(GetParam(), domain, true, "routed-0", std::chrono::seconds(30));
  EXPECT_GT(routed, 0) << "a routing client got no answer within 30 s (" << routed << ")";
  const double unrouted = first_answer_s(GetParam(), domain, false, "unrouted-0", std::chrono::seconds(40));
  std::printf("first answer: routing client %.2f s, client that does not route %.2f s\n", routed, unrouted);
  // Held for the 5 s route wait, then decided by the participant's readers;
  // without that decision the answers would wait the 60 s limit.
  EXPECT_GE(unrouted, 4.0) << "answers reached a client that does not route before the route wait";
  EXPECT_LT(unrouted, 30.0) << "a client that does not route got no answer within 30 s (" << unrouted << ")";
  EXPECT_GT(unrouted, 0);
}

INSTANTIATE_TEST_SUITE_P(Vendors, RouteFallback, ::testing::Values(DdsVendor::kCyclone, DdsVendor::kFastDds),
                         [](const ::testing::TestParamInfo<DdsVendor>& p) { return std::string(to_string(p.param)); });

}  // namespace
}  // namespace terraloc::wire
