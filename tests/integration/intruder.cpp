// A would-be vehicle for the security tests: joins the domain as a client
// (unsecured, or with whatever security files it is given), and for a fixed
// time opens a session and publishes attitude samples for its own vehicle id
// whether or not anything matched, while counting every estimate it receives
// (any vehicle). Prints one line: "matched M estimates E published P".
// Exit status 0 whatever was received: the test script judges the numbers.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <thread>

#include "wire/endpoints.hpp"

int main(int argc, char** argv) {
  using namespace terraloc::wire;
  std::string dds = "cyclone", id = "intruder-vehicle", security_dir, identity = "vehicle";
  std::uint32_t domain = 0;
  double seconds = 6.0, rate_hz = 100.0;
  CLI::App app{"terraloc security test: an unauthorised client that publishes regardless of matching"};
  app.add_option("--dds", dds, "cyclone|fastdds")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->capture_default_str();
  app.add_option("--id", id, "Vehicle id it publishes for")->capture_default_str();
  app.add_option("--seconds", seconds, "How long it tries")->capture_default_str();
  app.add_option("--rate", rate_hz, "Samples per second")->capture_default_str();
  app.add_option("--security-dir", security_dir, "Security files (e.g. from another CA); default: none");
  app.add_option("--identity", identity, "Identity in --security-dir")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  TransportOptions o;
  const auto v = parse_vendor(dds);
  if (!v) return std::fprintf(stderr, "--dds must be cyclone or fastdds\n"), 2;
  o.vendor = *v;
  o.domain = domain;
  o.role = TransportRole::kClient;
  o.max_blocking = std::chrono::milliseconds(50);
  if (!security_dir.empty()) o.security = SecurityFiles::from_directory(security_dir, identity);
  auto t = make_vehicle_endpoint(o);
  std::atomic<std::uint64_t> estimates{0};
  t->set_estimate_handler([&](std::vector<EstimateMsg>& b) { estimates += b.size(); });
  if (const terraloc::Status st = t->start(); !st) {
    // A participant the domain rejects at creation is also an intruder kept out.
    std::printf("matched 0 estimates 0 published 0 (start failed: %s)\n", st.error().c_str());
    return 0;
  }
  ControlMsg open;
  open.vehicle_id = id;
  open.sensor_profile = "HG1700";
  open.rate_hz = rate_hz;
  SampleMsg s;
  s.vehicle_id = id;
  std::uint64_t published = 0;
  bool matched = false;
  const auto t0 = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / rate_hz);
  for (std::uint64_t k = 0;; ++k) {
    const auto now = std::chrono::steady_clock::now();
    if (now - t0 >= std::chrono::duration<double>(seconds)) break;
    matched = matched || t->all_matched();
    if (k % static_cast<std::uint64_t>(rate_hz) == 0) t->publish(open);  // once a second
    s.seq = k;
    s.t_s = static_cast<double>(k) / rate_hz;
    s.pitch_deg = 1.0;
    if (t->publish(s)) published++;
    std::this_thread::sleep_until(
        t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * (k + 1)));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // late estimates still count
  t->stop();
  std::printf("matched %d estimates %llu published %llu\n", matched ? 1 : 0,
              static_cast<unsigned long long>(estimates.load()), static_cast<unsigned long long>(published));
  return 0;
}
