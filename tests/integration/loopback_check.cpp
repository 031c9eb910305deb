// End-to-end loopback check of one vendor pairing: starts terraloc-server
// (--dds SERVER) as a child process, opens N vehicles through the client
// library (--client-dds CLIENT), streams simulated attitude, and requires that
// every sample is answered and that every answer equals what an offline
// TerrainTracker computes for the same samples. Every wait is bounded.
// --batch: the server also takes fleet batches, and every vehicle drives
// twice, once per vehicle and once (same samples, another id) through a
// batching connection; both must be answered in full and identically.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <fstream>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/drive_sim.hpp"
#include "track/terrain_tracker.hpp"
#include "track/tracking_run.hpp"
#include "harness/harness.hpp"


namespace {

using namespace terraloc;
using Clock = std::chrono::steady_clock;
using harness::close_enough;
using harness::reap;
using harness::secs;


struct Vehicle {
  std::string id;
  bool batched = false;  ///< --batch: the twin driving through the batching connection
  const SensorProfile* profile = nullptr;
  client::SessionSpec spec;
  std::vector<client::AttitudeReading> readings;
  std::mutex mu;
  std::vector<client::PositionFix> fixes;
};


pid_t spawn_server(const std::string& bin, const std::string& dds, int domain, const std::string& log,
                   bool batch) {
  std::vector<std::string> args = {bin, "--dds", dds, "--domain", std::to_string(domain), "--workers", "2",
                                   "--inactivity-timeout", "60"};
  // No operator endpoint: concurrent checks would contend for its default port.
  args.push_back("--no-http");
  if (batch) args.push_back("--batch");
  if (const char* cfg = std::getenv("TL_SERVER_CONFIG")) {  // optional server --config for experiments
    args.push_back("--config");
    args.push_back(cfg);
  }
  return harness::spawn(args, log, SIGTERM);
}

}  // namespace

int main(int argc, char** argv) {
  std::string server_bin, server_dds = "cyclone", client_dds = "cyclone", log = "server.log";
  int domain = 0, vehicles = 50, samples = 300;
  double rate = 100.0, pause_s = 0.0;
  int pause_after = -1;
  bool batch = false;
  CLI::App app{"terraloc loopback check"};
  app.add_flag("--batch", batch, "Also drive every vehicle through a fleet-batching connection and compare");
  app.add_option("--server-bin", server_bin)->required();
  app.add_option("--server-dds", server_dds);
  app.add_option("--client-dds", client_dds);
  app.add_option("--domain", domain);
  app.add_option("--vehicles", vehicles);
  app.add_option("--samples", samples, "per vehicle");
  app.add_option("--rate", rate, "publish rate per vehicle [Hz]");
  app.add_option("--server-log", log);
  app.add_option("--pause-after", pause_after,
                 "after this many samples per vehicle, publish nothing for --pause-s (the sample times run on)");
  app.add_option("--pause-s", pause_s, "wall-time pause [s] (an idle fleet: the server releases its estimate "
                                       "instances, sessions.estimate_release_s)");
  CLI11_PARSE(app, argc, argv);
  if (pause_s < 0 || pause_s > 60) return std::fprintf(stderr, "--pause-s must be in [0, 60]\n"), 2;

  const auto t_start = Clock::now();
  // Arrange: drives on a realisation of the builtin map, four sensor grades.
  const AttitudeMap map = default_map();
  auto road = perturbed_map(map, PerturbOptions{}, 77);
  if (!road) return std::fprintf(stderr, "road: %s\n", road.error().c_str()), 1;
  const char* sensors[] = {"HG1700", "Landmark30", "Landmark10", "ADIS16367"};
  std::vector<std::unique_ptr<Vehicle>> fleet;
  for (int i = 0; i < vehicles; ++i) {
    auto v = std::make_unique<Vehicle>();
    v->id = "loopback-vehicle-" + std::to_string(i);
    v->profile = SensorCatalog::builtin().find(sensors[i % 4]);
    if (!v->profile) return std::fprintf(stderr, "no profile %s\n", sensors[i % 4]), 1;
    DriveOptions d;
    d.rate_hz = rate;
    d.duration_s = samples / rate + 0.5;
    auto dr = simulate_drive(*road, d, 1000 + static_cast<std::uint64_t>(i));
    if (!dr) return std::fprintf(stderr, "drive: %s\n", dr.error().c_str()), 1;
    AttitudeSensorOptions so;
    so.gyro = v->profile->gyro;
    AttitudeSensor pitch(so, 1.0 / rate, 10 + static_cast<std::uint64_t>(i)),
        roll(so, 1.0 / rate, 5000 + static_cast<std::uint64_t>(i));
    for (int k = 0; k < samples; ++k) {
      const TruthSample& t = dr->samples[static_cast<std::size_t>(k)];
      client::AttitudeReading r;
      r.t_s = t.t_s;
      r.pitch_deg = pitch.measure(t.pitch_deg, t.pitch_rate_dps);
      if (std::isfinite(t.roll_deg)) r.roll_deg = roll.measure(t.roll_deg, t.roll_rate_dps);
      v->readings.push_back(r);
    }
    const TruthSample& t0 = dr->samples.front();
    v->spec.sensor_profile = v->profile->name;
    v->spec.rate_hz = rate;
    v->spec.t0_s = t0.t_s - 1.0 / rate;
    v->spec.start = client::StartHint{t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0};
    if (batch) {
      auto twin = std::make_unique<Vehicle>();
      twin->id = "loopback-batched-" + std::to_string(i);
      twin->batched = true;
      twin->profile = v->profile;
      twin->spec = v->spec;
      twin->readings = v->readings;
      fleet.push_back(std::move(v));
      fleet.push_back(std::move(twin));
    } else {
      fleet.push_back(std::move(v));
    }
  }

  const pid_t server = spawn_server(server_bin, server_dds, domain, log, batch);
  if (server <= 0) return std::fprintf(stderr, "cannot start %s\n", server_bin.c_str()), 1;
  int failures = 0;
  {
    const auto t_match = Clock::now();
    std::string why;
    std::unique_ptr<client::Connection> conn, bconn;
    if (auto created = client::Connection::create(
            {client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)}))
      conn = std::move(created).value();
    else
      why = created.error();
    if (conn && batch) {
      client::ConnectionOptions bo{client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)};
      bo.batch = true;
      if (auto created = client::Connection::create(bo)) {
        bconn = std::move(created).value();
      } else {
        why = created.error();
        conn.reset();
      }
    }
    if (!conn) {
      std::fprintf(stderr, "connect: %s\n", why.c_str());
      kill(server, SIGTERM);
      reap(server, 10);
      return 1;
    }
    std::printf("matched after %.2f s\n", secs(t_match));
    std::vector<std::unique_ptr<client::VehicleClient>> clients;
    const auto t_open = Clock::now();
    for (auto& v : fleet) {
      auto c = std::make_unique<client::VehicleClient>(v->batched ? *bconn : *conn, v->id);
      Vehicle* raw = v.get();
      c->on_fix([raw](const client::PositionFix& f) {
        std::lock_guard l(raw->mu);
        raw->fixes.push_back(f);
      });
      if (const Status st = c->open(v->spec, std::chrono::seconds(10)); !st) {
        std::fprintf(stderr, "open %s: %s\n", v->id.c_str(), st.error().c_str());
        failures++;
      }
      clients.push_back(std::move(c));
    }
    std::printf("%zu sessions opened in %.2f s\n", fleet.size(), secs(t_open));

    // Act: stream at `rate` per vehicle, all vehicles at once.
    const auto t_pub = Clock::now();
    auto t_base = t_pub;
    for (int k = 0; k < samples; ++k) {
      if (k == pause_after && pause_s > 0) {
        std::this_thread::sleep_for(std::chrono::duration<double>(pause_s));
        t_base += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(pause_s));
      }
      for (std::size_t i = 0; i < fleet.size(); ++i)
        if (!clients[i]->publish(fleet[i]->readings[static_cast<std::size_t>(k)])) failures++;
      if (bconn) bconn->flush();  // this period's samples of every batched vehicle: one AttitudeBatch
      std::this_thread::sleep_until(t_base + std::chrono::duration<double>((k + 1) / rate));
    }
    const double pub_s = secs(t_pub);
    bool all = true;
    const auto answer_deadline = Clock::now() + std::chrono::seconds(20);
    for (auto& c : clients) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(answer_deadline - Clock::now());
      all = c->wait_for_fixes(static_cast<std::size_t>(samples),
                              std::max(left, std::chrono::milliseconds(0))) &&
            all;
    }
    std::printf("published %zu x %d samples in %.2f s; all answered %.2f s after the first: %s\n", fleet.size(),
                samples, pub_s, secs(t_pub), all ? "yes" : "NO");
    for (auto& c : clients) c->close();
    clients.clear();
  }
  kill(server, SIGTERM);
  const int rc = reap(server, 15);
  if (rc != 0) {
    std::fprintf(stderr, "server exit status %d (log %s)\n", rc, log.c_str());
    failures++;
  }

  // With a pause: a Cyclone server released every vehicle's estimate instance
  // after the open and again during the pause (its final log line counts
  // them); a Fast DDS server releases none (ServerEndpoint::release).
  if (pause_s > 0 && server_dds == "cyclone") {
    std::ifstream in(log);
    std::string line;
    long released = -1;
    const std::string key = "estimate instances released ";
    while (std::getline(in, line))
      if (const auto at = line.find(key); at != std::string::npos && line.find("final:") != std::string::npos)
        released = std::atol(line.c_str() + at + key.size());
    std::printf("server released %ld estimate instances\n", released);
    if (released < 2L * vehicles) {
      std::fprintf(stderr, "expected >= %d estimate releases (open + pause), server log says %ld (%s)\n",
                   2 * vehicles, released, log.c_str());
      failures++;
    }
  }

  // Assert: every sample answered once, in order, equal to the offline tracker.
  std::size_t compared = 0, mismatched = 0;
  double max_diff = 0;
  for (auto& v : fleet) {
    if (v->fixes.size() != v->readings.size()) {
      std::size_t first_gap = 0;
      while (first_gap < v->fixes.size() && v->fixes[first_gap].seq == first_gap) first_gap++;
      if (failures < 8)
        std::fprintf(stderr, "%s: %zu answers for %zu samples, first missing seq %zu\n", v->id.c_str(),
                     v->fixes.size(), v->readings.size(), first_gap);
      failures++;
      continue;
    }
    const auto expect = harness::offline_answers(map, *v->profile, rate, v->spec, v->readings);
    for (std::size_t k = 0; k < v->readings.size(); ++k) {
      const SampleVerdict verdict = expect[k].verdict;
      const TrackEstimate& e = expect[k].estimate;
      const client::PositionFix& f = v->fixes[k];
      compared++;
      max_diff = std::max({max_diff, std::abs(f.s_m - e.s_m), std::abs(f.v_mps - e.v_mps)});
      if (f.seq != k || f.verdict != static_cast<std::uint8_t>(verdict) || f.segment != e.segment ||
          !close_enough(f.s_m, e.s_m) || !close_enough(f.sigma_s_m, e.sigma_s_m) ||
          !close_enough(f.v_mps, e.v_mps) || !close_enough(f.nis, e.nis)) {
        if (mismatched++ < 5)
          std::fprintf(stderr, "%s k=%zu: seq %llu seg %u s %.9f v %.9f | offline seg %u s %.9f v %.9f\n",
                       v->id.c_str(), k, static_cast<unsigned long long>(f.seq), f.segment, f.s_m, f.v_mps,
                       e.segment, e.s_m, e.v_mps);
      }
    }
  }
  if (mismatched) failures++;
  // --batch: each batched twin's answers equal its per-vehicle twin's, field by field.
  std::size_t twins = 0, twin_mismatched = 0;
  for (std::size_t i = 0; batch && i + 1 < fleet.size(); i += 2) {
    const Vehicle& a = *fleet[i];
    const Vehicle& b = *fleet[i + 1];
    if (a.fixes.size() != b.fixes.size()) {
      std::fprintf(stderr, "%s: %zu answers, %s: %zu\n", a.id.c_str(), a.fixes.size(), b.id.c_str(), b.fixes.size());
      twin_mismatched++;
      continue;
    }
    for (std::size_t k = 0; k < a.fixes.size(); ++k) {
      const client::PositionFix &x = a.fixes[k], &y = b.fixes[k];
      twins++;
      if (x.seq != y.seq || x.verdict != y.verdict || x.segment != y.segment || x.s_m != y.s_m ||
          x.sigma_s_m != y.sigma_s_m || x.v_mps != y.v_mps || x.sigma_v_mps != y.sigma_v_mps || x.x_m != y.x_m ||
          x.y_m != y.y_m || x.lat_deg != y.lat_deg || x.status != y.status || x.nis != y.nis ||
          x.reason != y.reason || x.t_s != y.t_s) {
        if (twin_mismatched++ < 5)
          std::fprintf(stderr, "%s / %s k=%zu: answers differ (s %.9f / %.9f)\n", a.id.c_str(), b.id.c_str(), k,
                       x.s_m, y.s_m);
      }
    }
  }
  if (batch) {
    std::printf("batched vs per-vehicle twins: %zu answers compared, %zu differ\n", twins, twin_mismatched);
    if (twin_mismatched || twins == 0) failures++;
  }
  std::printf(
      "%s server <-> %s clients: %d vehicles, %zu answers compared with the offline tracker, %zu mismatched, "
      "max |diff| %.3g; total %.2f s -> %s\n",
      server_dds.c_str(), client_dds.c_str(), static_cast<int>(fleet.size()), compared, mismatched, max_diff, secs(t_start),
      failures ? "FAIL" : "PASS");
  return failures ? 1 : 0;
}
