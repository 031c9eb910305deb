// The bare DDS cost of one answered vehicle sample: a stand-in for
// terraloc-server that takes the same attitude samples and writes the same
// estimate type through the same transport (terraloc_wire, same QoS), but
// answers each sample from one writer thread (as the server's worker does)
// without session or tracker. `terraloc load --server-pid <this pid>` then reports its CPU per
// level, to set against terraloc-server's at the same rate
// (bench/cpu_vs_bare.sh, docs/PERFORMANCE.md).
#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "wire/endpoints.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

}  // namespace

int main(int argc, char** argv) {
  using namespace terraloc::wire;
  std::string dds = "cyclone";
  TransportOptions o;
  double seconds = 600.0;
  CLI::App app{"Echo server: answers every attitude sample with an estimate (no tracker), for CPU comparisons"};
  app.add_option("--dds", dds, "DDS implementation: cyclone|fastdds")->capture_default_str();
  app.add_option("--domain", o.domain, "DDS domain id")->capture_default_str();
  app.add_option("--writer-max-instances", o.writer_max_instances, "Vehicles the estimate writer may hold")
      ->capture_default_str();
  app.add_option("--seconds", seconds, "Exit after this long [s]")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto vendor = parse_vendor(dds);
  if (!vendor) {
    std::fprintf(stderr, "dds_echo: --dds must be cyclone or fastdds, not '%s'\n", dds.c_str());
    return 2;
  }
  o.vendor = *vendor;
  o.role = TransportRole::kServer;
  auto t = make_server_endpoint(o);
  std::atomic<std::uint64_t> answered{0}, failed{0};
  std::mutex mu;
  std::condition_variable cv;
  std::vector<SampleMsg> pending;
  bool done = false;
  t->set_sample_handler([&](std::vector<SampleMsg>& batch) {
    {
      std::lock_guard l(mu);
      pending.insert(pending.end(), batch.begin(), batch.end());
    }
    cv.notify_one();
  });
  std::thread writer([&] {
    std::vector<SampleMsg> work;
    for (;;) {
      {
        std::unique_lock l(mu);
        cv.wait(l, [&] { return done || !pending.empty(); });
        if (done && pending.empty()) return;
        work.swap(pending);
      }
      for (const SampleMsg& s : work) {
        EstimateMsg e;
        e.vehicle_id = s.vehicle_id;
        e.t_s = s.t_s;
        e.seq = s.seq;
        (t->publish(e) ? answered : failed)++;
      }
      t->flush();
      work.clear();
    }
  });
  t->set_control_handler([&](std::vector<ControlMsg>& batch) {
    for (const ControlMsg& c : batch) {
      EstimateMsg e;
      e.vehicle_id = c.vehicle_id;
      e.kind = c.kind == ControlKind::kOpen ? EstimateKind::kOpened : EstimateKind::kClosed;
      if (!t->publish(e)) failed++;
    }
    t->flush();  // with Cyclone write batching the acks would wait for the next sample burst
  });
  auto stop_writer = [&] {
    {
      std::lock_guard l(mu);
      done = true;
    }
    cv.notify_one();
    writer.join();
  };
  if (const terraloc::Status st = t->start(); !st) {
    std::fprintf(stderr, "dds_echo: %s\n", st.error().c_str());
    stop_writer();
    return 1;
  }
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!g_stop && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  stop_writer();
  t->stop();
  std::printf("dds_echo: %llu answered, %llu failed writes\n", static_cast<unsigned long long>(answered.load()),
              static_cast<unsigned long long>(failed.load()));
  return 0;
}
