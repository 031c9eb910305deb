// Hot-standby failover check of one vendor pairing: starts a primary and a
// standby terraloc-server (--ha-role), opens N vehicles through the client
// library, streams at `rate`, then kills the primary (SIGKILL, or SIGTERM for
// a graceful stop) mid-stream. Per vehicle it measures the largest time
// between two received estimates, missing and duplicate answers (by seq),
// and requires: the standby becomes active, every vehicle's answers continue
// to the last sample, every answer equals the offline TerrainTracker (no
// session lost or reset), the largest gap is under --gap-bound. Optionally
// restarts the primary and requires it to stay muted (no preemption).
// Prints one JSON line with the figures (docs/RELIABILITY.md). Every wait is bounded.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "harness/harness.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/drive_sim.hpp"
#include "track/terrain_tracker.hpp"
#include "track/tracking_run.hpp"

// Last: a macro of its includes breaks Eigen headers included after it.
#include <httplib.h>

namespace {

using namespace terraloc;
using Clock = std::chrono::steady_clock;
using harness::close_enough;
using harness::reap;
using harness::secs;
using harness::spawn;
using nlohmann::json;

struct Fix {
  client::PositionFix f;
  Clock::time_point at;
};

struct Vehicle {
  std::string id;
  const SensorProfile* profile = nullptr;
  client::SessionSpec spec;
  std::vector<client::AttitudeReading> readings;
  std::mutex mu;
  std::vector<Fix> fixes;
};

/// GET http://127.0.0.1:port/api/server as JSON (null when unreachable).
json server_info(int port) { return harness::get_json(port, "/api/server").value_or(json()); }

/// process_cpu_seconds_total from http://127.0.0.1:port/metrics (-1 when unreachable).
double cpu_seconds(int port) {
  const auto body = harness::get_text(port, "/metrics");
  const std::string key = "\nprocess_cpu_seconds_total ";
  const auto at = body ? body->find(key) : std::string::npos;
  return at == std::string::npos ? -1 : std::atof(body->c_str() + at + key.size());
}

/// Polls until pred(info) holds; false after timeout_s.
template <typename Pred>
bool wait_info(int port, double timeout_s, Pred pred) {
  return harness::wait_until(timeout_s, [&] {
    const json j = server_info(port);
    return j.is_object() && pred(j);
  });
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, std::floor(p * (v.size() - 1) + 0.5)))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string server_bin, server_dds = "cyclone", client_dds = "cyclone", log_prefix = "failover",
                          mode = "kill", server_config;
  int domain = 130, vehicles = 20, port = 18830;
  double rate = 100.0, seconds = 8.0, stop_at = 3.0, gap_bound = 1.5, restart_at = -1;
  CLI::App app{"terraloc hot-standby failover check"};
  app.add_option("--server-bin", server_bin, "terraloc-server executable")->required();
  app.add_option("--server-dds", server_dds, "Vendor of both servers: cyclone|fastdds");
  app.add_option("--client-dds", client_dds, "Vendor of the fleet: cyclone|fastdds");
  app.add_option("--domain", domain, "DDS domain id");
  app.add_option("--port", port, "HTTP port of the primary; the standby uses +1, the restarted primary +2");
  app.add_option("--vehicles", vehicles, "Fleet size");
  app.add_option("--rate", rate, "Samples per second per vehicle");
  app.add_option("--seconds", seconds, "Streaming duration [s]");
  app.add_option("--stop-at", stop_at, "Stop the primary this long into the stream [s]");
  app.add_option("--mode", mode, "kill (SIGKILL) | term (graceful SIGTERM)")
      ->check(CLI::IsMember({"kill", "term"}));
  app.add_option("--gap-bound", gap_bound, "Largest allowed gap between estimates per vehicle [s]");
  app.add_option("--restart-primary-at", restart_at,
                 "Start a new primary this long into the stream; it must stay muted (<0: no)");
  app.add_option("--server-config", server_config, "Extra --config file for every server (experiments)");
  bool batch = false;
  long max_missing = -1;
  app.add_option("--max-missing", max_missing, "Fail when more answers than this are missing (-1: not checked)");
  app.add_flag("--batch", batch, "Fleet batches: the servers with --batch, the fleet through a batching connection");
  app.add_option("--log-prefix", log_prefix, "Server logs: PREFIX-primary.log, PREFIX-standby.log, ...");
  CLI11_PARSE(app, argc, argv);

  const auto t_start = Clock::now();
  const int samples = static_cast<int>(std::lround(seconds * rate));
  const AttitudeMap map = default_map();
  auto road = perturbed_map(map, PerturbOptions{}, 77);
  if (!road) return std::fprintf(stderr, "road: %s\n", road.error().c_str()), 1;
  const char* sensors[] = {"HG1700", "Landmark30", "Landmark10", "ADIS16367"};
  std::vector<std::unique_ptr<Vehicle>> fleet;
  for (int i = 0; i < vehicles; ++i) {
    auto v = std::make_unique<Vehicle>();
    v->id = "failover-vehicle-" + std::to_string(i);
    v->profile = SensorCatalog::builtin().find(sensors[i % 4]);
    DriveOptions d;
    d.rate_hz = rate;
    d.duration_s = samples / rate + 0.5;
    auto dr = simulate_drive(*road, d, 2000 + static_cast<std::uint64_t>(i));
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
    fleet.push_back(std::move(v));
  }

  auto server_args = [&](const char* role, const std::string& id, int http_port) {
    std::vector<std::string> a{server_bin,
                               "--dds",
                               server_dds,
                               "--domain",
                               std::to_string(domain),
                               "--workers",
                               "2",
                               "--inactivity-timeout",
                               "60",
                               "--ha-role",
                               role,
                               "--server-id",
                               id,
                               "--http-port",
                               std::to_string(http_port)};
    if (!server_config.empty()) a.insert(a.end(), {"--config", server_config});
    if (batch) a.push_back("--batch");
    return a;
  };
  int failures = 0;
  auto fail = [&](const std::string& what) {
    std::fprintf(stderr, "FAIL: %s\n", what.c_str());
    failures++;
  };
  pid_t primary = spawn(server_args("primary", "primary-1", port), log_prefix + "-primary.log");
  pid_t standby = spawn(server_args("standby", "standby-1", port + 1), log_prefix + "-standby.log");
  pid_t primary2 = -1;
  auto cleanup = [&] {
    for (pid_t p : {primary, standby, primary2})
      if (p > 0) kill(p, SIGKILL), waitpid(p, nullptr, 0);
  };
  // The primary must be the active one before the fleet opens.
  if (!wait_info(port, 20, [](const json& j) { return j["ha"]["active"] == true; }) ||
      !wait_info(port + 1, 20, [](const json& j) { return j["ha"]["active"] == false; })) {
    cleanup();
    return std::fprintf(stderr, "FAIL: primary not active / standby not muted (logs %s-*.log)\n",
                        log_prefix.c_str()),
           1;
  }
  double t_kill_rel = -1;
  Clock::time_point t_stop = Clock::now();
  json report;
  {
    client::ConnectionOptions co{client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)};
    co.batch = batch;
    auto created = client::Connection::create(co);
    if (!created) {
      cleanup();
      return std::fprintf(stderr, "FAIL: connect: %s\n", created.error().c_str()), 1;
    }
    const std::unique_ptr<client::Connection> conn = std::move(created).value();
    std::vector<std::unique_ptr<client::VehicleClient>> clients;
    for (auto& v : fleet) {
      auto c = std::make_unique<client::VehicleClient>(*conn, v->id);
      Vehicle* raw = v.get();
      c->on_fix([raw](const client::PositionFix& f) {
        std::lock_guard l(raw->mu);
        raw->fixes.push_back({f, Clock::now()});
      });
      clients.push_back(std::move(c));
    }
    // The standby must hold every session too: it hears the same opens once its
    // reader has matched the fleet's writer, which can lag the primary's match
    // (Connection::create waits for one server). Re-opening before the first
    // sample restarts identical sessions on both servers. On a busy machine
    // that match can take tens of seconds (Fast DDS servers): up to 6 × 6 s.
    bool standby_has_all = false;
    for (int attempt = 0; attempt < 6 && !standby_has_all; ++attempt) {
      for (std::size_t i = 0; i < clients.size(); ++i)
        if (const Status st = clients[i]->open(fleet[i]->spec, std::chrono::seconds(10)); !st)
          fail("open " + fleet[i]->id + ": " + st.error());
      standby_has_all = wait_info(port + 1, 6, [&](const json& j) { return j["sessions"] == vehicles; });
    }
    if (!standby_has_all) fail("standby does not hold all " + std::to_string(vehicles) + " sessions");

    const auto t_pub = Clock::now();
    const double cpu0_primary = cpu_seconds(port), cpu0_standby = cpu_seconds(port + 1);
    bool stopped = false, restarted = false;
    for (int k = 0; k < samples; ++k) {
      for (std::size_t i = 0; i < fleet.size(); ++i)
        if (!clients[i]->publish(fleet[i]->readings[static_cast<std::size_t>(k)])) failures++;
      conn->flush();  // with --batch: this period's samples as one AttitudeBatch
      const double t = (k + 1) / rate;
      if (!stopped && t >= stop_at) {
        // CPU share of each server while both track the fleet (the standby's cost).
        const double dt = secs(t_pub);
        report["cpu_primary_pct"] = 100.0 * (cpu_seconds(port) - cpu0_primary) / dt;
        report["cpu_standby_pct"] = 100.0 * (cpu_seconds(port + 1) - cpu0_standby) / dt;
        kill(primary, mode == "kill" ? SIGKILL : SIGTERM);
        t_kill_rel = secs(t_pub);
        t_stop = Clock::now();
        stopped = true;
      }
      if (!restarted && restart_at >= 0 && t >= restart_at) {
        primary2 = spawn(server_args("primary", "primary-2", port + 2), log_prefix + "-primary2.log");
        restarted = true;
      }
      std::this_thread::sleep_until(t_pub + std::chrono::duration<double>(t));
    }
    const auto answer_deadline = Clock::now() + std::chrono::seconds(10);
    for (std::size_t i = 0; i < clients.size(); ++i) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(answer_deadline - Clock::now());
      // Until the last sample's answer arrived (count is not enough with duplicates).
      while (Clock::now() < answer_deadline) {
        {
          std::lock_guard l(fleet[i]->mu);
          if (!fleet[i]->fixes.empty() &&
              fleet[i]->fixes.back().f.seq == static_cast<std::uint64_t>(samples - 1))
            break;
        }
        clients[i]->wait_for_fixes(clients[i]->fixes_received() + 1,
                                   std::min(left, std::chrono::milliseconds(100)));
      }
    }
    const int rc_primary = reap(primary, 10);
    primary = -1;
    if (mode == "term" && rc_primary != 0) fail("primary exit status " + std::to_string(rc_primary));
    // A takeover before the kill (a heartbeat thread starved past takeover_after_s
    // on a loaded machine) is resolved by the rank rule; it shows as takeovers > 1
    // and as duplicates_dropped at the clients (reported, not failed).
    const json si = server_info(port + 1);
    if (!(si.is_object() && si["ha"]["active"] == true && si["ha"]["takeovers"] >= 1))
      fail("standby not active after the primary stopped: " + si.dump());
    report["standby_takeovers"] = si.is_object() ? si["ha"]["takeovers"] : json(nullptr);
    {
      httplib::Client c("127.0.0.1", port + 1);
      auto m = c.Get("/metrics");
      if (!m || m->body.find("\nterraloc_ha_active 1\n") == std::string::npos ||
          m->body.find("\nterraloc_ha_takeovers_total ") == std::string::npos)
        fail("standby /metrics lacks terraloc_ha_active 1 / terraloc_ha_takeovers_total");
    }
    if (restarted) {
      const json p2 = server_info(port + 2);
      if (!(p2.is_object() && p2["ha"]["active"] == false))
        fail("restarted primary is not muted (split brain): " + p2.dump());
      report["restarted_primary_active"] = p2.is_object() ? p2["ha"]["active"] : json(nullptr);
    }
    std::size_t dropped = 0;  // re-sent at takeover, delivered once by the client library
    for (auto& c : clients) dropped += c->duplicates_dropped();
    report["duplicates_dropped"] = dropped;
    for (auto& c : clients) c->close();
    clients.clear();
    report["t_stop_s"] = t_kill_rel;
    report["publish_s"] = secs(t_pub);
  }
  if (primary2 > 0) {
    kill(primary2, SIGTERM);
    if (reap(primary2, 15) != 0) fail("restarted primary exit status");
    primary2 = -1;
  }
  kill(standby, SIGTERM);
  if (const int rc = reap(standby, 15); rc != 0) fail("standby exit status " + std::to_string(rc));
  standby = -1;

  // Per vehicle: gaps, missing, duplicates, and every answer equal to the offline tracker.
  std::vector<double> gaps, gap_starts;  // largest gap per vehicle, and when it began (s after the stop)
  std::size_t missing_total = 0, dup_total = 0, mismatched = 0, compared = 0, max_missing_run = 0;
  int not_tracking = 0;
  for (auto& v : fleet) {
    std::lock_guard l(v->mu);
    double gap = 0, gap_at = 0;
    for (std::size_t i = 1; i < v->fixes.size(); ++i)
      if (const double g = secs(v->fixes[i - 1].at, v->fixes[i].at); g > gap) {
        gap = g;
        gap_at = secs(t_stop, v->fixes[i - 1].at);
      }
    gaps.push_back(gap);
    gap_starts.push_back(gap_at);
    std::vector<int> count(static_cast<std::size_t>(samples), 0);
    for (const Fix& f : v->fixes)
      if (f.f.seq < count.size()) count[f.f.seq]++;
    std::size_t run = 0, missing = 0, dups = 0;
    for (int c : count) {
      missing += c == 0;
      dups += c > 1 ? static_cast<std::size_t>(c - 1) : 0;
      run = c == 0 ? run + 1 : 0;
      max_missing_run = std::max(max_missing_run, run);
    }
    missing_total += missing;
    dup_total += dups;
    if (gap > gap_bound)
      fail(v->id + ": largest gap " + std::to_string(gap) + " s > " + std::to_string(gap_bound));
    if (v->fixes.empty() || v->fixes.back().f.seq != static_cast<std::uint64_t>(samples - 1)) {
      fail(v->id + ": answers stopped before the last sample (session lost)");
      continue;
    }
    if (v->fixes.back().f.status != 1)
      not_tracking++;  // reported: the sensor grade's business, not failover's
    // The standby's session must be the same filter: every answer, from either server,
    // equals the offline tracker fed the same samples.
    const auto expect = harness::offline_answers(map, *v->profile, rate, v->spec, v->readings);
    for (const Fix& f : v->fixes) {
      if (f.f.seq >= expect.size()) continue;
      const TrackEstimate& e = expect[f.f.seq].estimate;
      compared++;
      if (f.f.segment != e.segment || f.f.status != static_cast<std::uint8_t>(e.status) ||
          !close_enough(f.f.s_m, e.s_m) || !close_enough(f.f.v_mps, e.v_mps)) {
        if (mismatched++ < 5)
          std::fprintf(stderr, "%s seq %llu: s %.6f v %.6f | offline s %.6f v %.6f\n", v->id.c_str(),
                       static_cast<unsigned long long>(f.f.seq), f.f.s_m, f.f.v_mps, e.s_m, e.v_mps);
      }
    }
  }
  if (mismatched) fail(std::to_string(mismatched) + " answers differ from the offline tracker");
  if (dup_total > 0)
    fail(std::to_string(dup_total) + " answers delivered twice (the client library delivers each seq once)");
  if (max_missing >= 0 && missing_total > static_cast<std::size_t>(max_missing))
    fail(std::to_string(missing_total) + " answers missing (--max-missing " + std::to_string(max_missing) + ")");
  report["server_dds"] = server_dds;
  report["client_dds"] = client_dds;
  report["mode"] = mode;
  report["vehicles"] = vehicles;
  report["rate_hz"] = rate;
  report["gap_p50_s"] = percentile(gaps, 0.5);
  report["gap_max_s"] = percentile(gaps, 1.0);
  report["gap_start_p50_s"] = percentile(gap_starts, 0.5);  // relative to the stop signal
  report["missing"] = missing_total;
  report["max_missing_run"] = max_missing_run;
  report["duplicates"] = dup_total;
  report["compared"] = compared;
  report["mismatched"] = mismatched;
  report["not_tracking"] = not_tracking;
  report["total_s"] = secs(t_start);
  report["result"] = failures ? "FAIL" : "PASS";
  std::printf("%s\n", report.dump().c_str());
  return failures ? 1 : 0;
}
