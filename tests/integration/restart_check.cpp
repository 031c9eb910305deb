// Crash-and-restart check: terraloc-server with a state database tracks a
// fleet (client library, known starts, real-time 100 Hz); the server is
// killed with SIGKILL mid-run and started again on the same state database
// while the fleet keeps streaming. Requires: every session restored (count
// and ids), none re-opened, estimates back within a bound after the restart,
// counters carried over, and the tracking error against the simulated truth
// back within a bound. Every wait is bounded.
#include <signal.h>
#include <sqlite3.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "harness/harness.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/drive_sim.hpp"
#include "track/tracking_run.hpp"
#include "track/tracker_snapshot.hpp"

// After Eigen: a system header it pulls in defines a macro that breaks Eigen.
#include <httplib.h>

namespace {

using namespace terraloc;
using Clock = std::chrono::steady_clock;
using harness::get_json;
using harness::reap;
using harness::secs;
using harness::wait_ready;

pid_t spawn_server(const std::vector<std::string>& args, const std::string& log) { return harness::spawn(args, log); }

struct Received {
  client::PositionFix fix;
  Clock::time_point at;
};

struct Vehicle {
  std::string id;
  client::SessionSpec spec;
  Drive drive;
  std::vector<client::AttitudeReading> readings;
  std::mutex mu;
  std::vector<Received> fixes;
  std::size_t observed_after = 0, observed_last_seq = 0;  ///< --observer: answers the second reader got
};

/// vehicle id -> last_seq of its saved row (read after the kill, before the restart).
std::map<std::string, long long> saved_seqs(const std::string& path) {
  std::map<std::string, long long> out;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT vehicle_id, last_seq FROM sessions", -1, &st, nullptr) == SQLITE_OK)
      while (sqlite3_step(st) == SQLITE_ROW)
        out[reinterpret_cast<const char*>(sqlite3_column_text(st, 0))] =
            sqlite3_column_type(st, 1) == SQLITE_NULL ? -1 : sqlite3_column_int64(st, 1);
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return out;
}

std::size_t state_rows(const std::string& path) {
  sqlite3* db = nullptr;
  std::size_t n = static_cast<std::size_t>(-1);
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT count(*) FROM sessions", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      n = static_cast<std::size_t>(sqlite3_column_int64(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(db);
  return n;
}

double rms(const std::vector<double>& e) {
  double a = 0;
  for (double x : e) a += x * x;
  return e.empty() ? NAN : std::sqrt(a / static_cast<double>(e.size()));
}

}  // namespace

int main(int argc, char** argv) {
  std::string server_bin, dds = "cyclone", client_dds, state_db, log = "restart";
  int domain = 0, port = 0, vehicles = 20;
  double rate = 100.0, before_s = 12.0, after_s = 18.0, resume_bound_s = 10.0, error_bound_m = 3.0,
         max_out_fraction = 0.1;
  CLI::App app{
      "terraloc crash-and-restart check: kill -9 the server mid-run, restart it on its state database"};
  app.add_option("--server-bin", server_bin, "terraloc-server executable")->required();
  app.add_option("--dds", dds, "Server DDS implementation: cyclone|fastdds")->capture_default_str();
  app.add_option("--client-dds", client_dds, "Fleet DDS implementation (default: as the server)");
  app.add_option("--domain", domain, "DDS domain id")->required();
  app.add_option("--http-port", port, "Server HTTP port on loopback")->required();
  app.add_option("--state-db", state_db, "State database file (removed first)")->required();
  app.add_option("--vehicles", vehicles, "Fleet size")->capture_default_str();
  app.add_option("--rate", rate, "Samples per second per vehicle")->capture_default_str();
  app.add_option("--before", before_s, "Streaming time before the kill [s]")->capture_default_str();
  app.add_option("--after", after_s, "Streaming time after the restart [s]")->capture_default_str();
  app.add_option("--resume-bound", resume_bound_s, "Restart to first estimate, every vehicle, at most [s]")
      ->capture_default_str();
  app.add_option(
         "--error-bound", error_bound_m,
         "RMS along-road error over the last 5 s, every vehicle [m] (or the no-crash run's + 1 m if larger)")
      ->capture_default_str();
  app.add_option("--max-out-fraction", max_out_fraction,
                 "Share of the fleet that may stay outside the error bound (lost over the missed samples)")
      ->capture_default_str();
  bool observer = false;
  app.add_flag("--observer", observer,
               "Also read the estimates through a second, independent connection (diagnostic)");
  app.add_option("--log", log, "Server log path prefix (-1.log, -2.log)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (client_dds.empty()) client_dds = dds;

  // Arrange: drives on a realisation of the builtin map, two tactical-grade sensors.
  const AttitudeMap map = default_map();
  auto road = perturbed_map(map, PerturbOptions{}, 31);
  if (!road) return std::fprintf(stderr, "road: %s\n", road.error().c_str()), 1;
  const char* sensors[] = {"HG1700", "Landmark10"};
  const double total_s = before_s + after_s + 15.0;  // room for the restart time
  const std::size_t n_samples = static_cast<std::size_t>(total_s * rate);
  std::vector<std::unique_ptr<Vehicle>> fleet;
  for (int i = 0; i < vehicles; ++i) {
    auto v = std::make_unique<Vehicle>();
    v->id = "restart-vehicle-" + std::to_string(i);
    const SensorProfile* p = SensorCatalog::builtin().find(sensors[i % 2]);
    DriveOptions d;
    d.rate_hz = rate;
    d.duration_s = total_s + 1.0;
    // No stops: the tracker alone loses some vehicles at pull-aways (see
    // terrain_tracker_test), which would blur what this test measures.
    d.stop_probability = 0.0;
    auto dr = simulate_drive(*road, d, 700 + static_cast<std::uint64_t>(i));
    if (!dr) return std::fprintf(stderr, "drive: %s\n", dr.error().c_str()), 1;
    v->drive = std::move(dr).value();
    AttitudeSensorOptions so;
    so.gyro = p->gyro;
    AttitudeSensor pitch(so, 1.0 / rate, 40 + static_cast<std::uint64_t>(i)),
        roll(so, 1.0 / rate, 4000 + static_cast<std::uint64_t>(i));
    for (std::size_t k = 0; k < n_samples && k < v->drive.samples.size(); ++k) {
      const TruthSample& t = v->drive.samples[k];
      client::AttitudeReading r;
      r.t_s = t.t_s;
      r.pitch_deg = pitch.measure(t.pitch_deg, t.pitch_rate_dps);
      if (std::isfinite(t.roll_deg)) r.roll_deg = roll.measure(t.roll_deg, t.roll_rate_dps);
      v->readings.push_back(r);
    }
    const TruthSample& t0 = v->drive.samples.front();
    v->spec.sensor_profile = p->name;
    v->spec.rate_hz = rate;
    v->spec.t0_s = t0.t_s - 1.0 / rate;
    v->spec.start = client::StartHint{t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0};
    fleet.push_back(std::move(v));
  }

  std::remove(state_db.c_str());
  std::remove((state_db + "-wal").c_str());
  std::remove((state_db + "-shm").c_str());
  const std::vector<std::string> server_args = {server_bin,
                                                "--dds",
                                                dds,
                                                "--domain",
                                                std::to_string(domain),
                                                "--http-port",
                                                std::to_string(port),
                                                "--state-db",
                                                state_db,
                                                "--checkpoint-interval",
                                                "1",
                                                "--inactivity-timeout",
                                                "60"};
  int failures = 0;
  auto check = [&](bool ok, const std::string& what) {
    if (!ok) {
      std::fprintf(stderr, "FAIL: %s\n", what.c_str());
      failures++;
    }
    return ok;
  };
  pid_t server = spawn_server(server_args, log + "-1.log");
  if (!wait_ready(port, 20)) {
    std::fprintf(stderr, "server did not become ready (log %s-1.log)\n", log.c_str());
    kill(server, SIGKILL);
    reap(server, 5);
    return 1;
  }
  double restart_to_ready_s = NAN;
  std::size_t kill_k = 0, restart_k = 0, end_k = 0;
  Clock::time_point t_restart{};
  std::map<std::string, long long> saved;
  {
    // The raw answer stream: the restarted server answers again, identically,
    // what it had answered after its last checkpoint, and the replica below
    // steps exactly the samples it answered.
    client::ConnectionOptions co{client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)};
    co.deliver_repeats = true;
    auto created = client::Connection::create(co);
    if (!created) {
      std::fprintf(stderr, "connect: %s\n", created.error().c_str());
      kill(server, SIGKILL);
      reap(server, 5);
      return 1;
    }
    const std::unique_ptr<client::Connection> conn = std::move(created).value();
    std::unique_ptr<client::Connection> obs_conn;
    std::vector<std::unique_ptr<client::VehicleClient>> observers;
    std::atomic<bool> restarted{false};
    if (observer) {
      auto obs_created = client::Connection::create(
          {client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)});
      if (!obs_created) {
        std::fprintf(stderr, "observer connect: %s\n", obs_created.error().c_str());
        kill(server, SIGKILL);
        reap(server, 5);
        return 1;
      }
      obs_conn = std::move(obs_created).value();
      for (auto& v : fleet) {
        auto c = std::make_unique<client::VehicleClient>(*obs_conn, v->id);
        Vehicle* raw = v.get();
        c->on_fix([raw, &restarted](const client::PositionFix& f) {
          if (!restarted) return;
          std::lock_guard l(raw->mu);
          raw->observed_after++;
          raw->observed_last_seq = std::max<std::size_t>(raw->observed_last_seq, f.seq);
        });
        observers.push_back(std::move(c));
      }
    }
    std::vector<std::unique_ptr<client::VehicleClient>> clients;
    for (auto& v : fleet) {
      auto c = std::make_unique<client::VehicleClient>(*conn, v->id);
      Vehicle* raw = v.get();
      c->on_fix([raw](const client::PositionFix& f) {
        std::lock_guard l(raw->mu);
        raw->fixes.push_back({f, Clock::now()});
      });
      const Status opened = c->open(v->spec, std::chrono::seconds(10));
      check(opened.ok(), "open " + v->id + ": " + opened.error());
      clients.push_back(std::move(c));
    }

    // Act: one thread streams the whole time at `rate`; this one kills and restarts.
    std::atomic<std::size_t> k_now{0};
    std::atomic<bool> stop{false};
    std::thread streamer([&] {
      const auto t_pub = Clock::now();
      for (std::size_t k = 0; k < n_samples && !stop; ++k) {
        for (std::size_t i = 0; i < fleet.size(); ++i)
          if (k < fleet[i]->readings.size()) (void)clients[i]->publish(fleet[i]->readings[k]);
        k_now = k + 1;
        std::this_thread::sleep_until(t_pub +
                                      std::chrono::duration<double>(static_cast<double>(k + 1) / rate));
      }
    });
    std::this_thread::sleep_for(std::chrono::duration<double>(before_s));
    kill(server, SIGKILL);
    kill_k = k_now;
    const int rc = reap(server, 10);
    check(rc == 128 + SIGKILL, "first server was not killed by SIGKILL (status " + std::to_string(rc) + ")");
    saved = saved_seqs(state_db);
    check(saved.size() == static_cast<std::size_t>(vehicles),
          "state database holds " + std::to_string(saved.size()) + " sessions after the kill");
    t_restart = Clock::now();
    restarted = true;
    restart_k = k_now;
    server = spawn_server(server_args, log + "-2.log");
    check(wait_ready(port, 20), "restarted server ready");
    restart_to_ready_s = secs(t_restart);
    // Right after the restart, before any sample can have been tracked: the saved sessions.
    if (auto info = get_json(port, "/api/server")) {
      check(
          (*info)["sessions_restored"] == vehicles,
          "sessions restored: " + (*info)["sessions_restored"].dump() + ", want " + std::to_string(vehicles));
    } else {
      check(false, "GET /api/server after the restart");
    }
    // The session list is a snapshot the workers refresh (within ms of a
    // change): give it up to 1 s to show every restored session.
    std::set<std::string> ids, want;
    for (const auto& v : fleet) want.insert(v->id);
    std::optional<nlohmann::json> listing;
    for (int i = 0; i < 20 && ids != want; ++i) {
      if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      listing = get_json(port, "/api/sessions");
      ids.clear();
      if (listing)
        for (const auto& s : (*listing)["sessions"]) ids.insert(s["vehicle_id"].get<std::string>());
    }
    if (listing) {
      check(ids == want,
            "restored session ids differ from the fleet's (" + std::to_string(ids.size()) + " ids)");
    } else {
      check(false, "GET /api/sessions after the restart");
    }
    std::this_thread::sleep_until(
        t_restart + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(after_s)));
    stop = true;
    streamer.join();
    end_k = k_now;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // last answers
    if (auto info = get_json(port, "/api/server")) {
      check((*info)["sessions_opened"] == 0,
            "sessions opened after the restart: " + (*info)["sessions_opened"].dump() +
                " (a vehicle was re-opened)");
    } else {
      check(false, "GET /api/server at the end");
    }
    if (auto list = get_json(port, "/api/sessions")) {
      // Counters resume: every session has counted more samples than it was sent since the restart.
      for (const auto& s : (*list)["sessions"])
        check(s["samples"]["total"].get<std::size_t>() > end_k - restart_k,
              s["vehicle_id"].get<std::string>() + ": " + s["samples"]["total"].dump() +
                  " samples counted; its counters did not resume");
    }
    for (auto& c : clients) c->close();
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // one checkpoint deletes the rows
    clients.clear();
    observers.clear();
  }
  kill(server, SIGTERM);
  check(reap(server, 15) == 0, "restarted server's exit status (log " + log + "-2.log)");
  const std::size_t rows = state_rows(state_db);
  check(rows == 0, "state database keeps " + std::to_string(rows) + " rows after every vehicle closed");

  // Assert on the answers: resume time and tracking error before/after.
  std::vector<double> resume_s, before_rms, after_rms, gap_s;
  std::size_t out_of_bound = 0;
  std::size_t pre = 0, post = 0;
  std::size_t stale_total = 0, rate_limited_total = 0;
  for (auto& v : fleet) {
    std::lock_guard l(v->mu);
    const long long last_saved = saved.count(v->id) ? saved[v->id] : -1;
    double first_after = NAN;
    std::size_t v_post = 0, v_last_seq = 0;
    double v_last_at = NAN;
    std::vector<double> e_before, e_after;
    const double t_kill = v->readings[std::min(kill_k, v->readings.size() - 1)].t_s;
    const double t_end = v->readings[std::min(end_k, v->readings.size()) - 1].t_s;
    for (const Received& r : v->fixes) {
      const auto& f = r.fix;
      if (f.seq >= v->drive.samples.size()) continue;
      // Resumed: the first answer to a sample the dead server had not saved
      // (not one of the old samples a writer's history may deliver again).
      if (r.at > t_restart && static_cast<long long>(f.seq) > last_saved && !std::isfinite(first_after))
        first_after = secs(t_restart, r.at);
      bool wrong = false;
      const double e = std::abs(along_road_error(map, v->drive, f.seq, f.segment, f.s_m, &wrong));
      if (r.at < t_restart) {
        pre++;
        if (f.t_s > t_kill - 5.0) e_before.push_back(e);
      } else {
        post++;
        v_post++;
        v_last_seq = std::max<std::size_t>(v_last_seq, f.seq);
        v_last_at = secs(t_restart, r.at);
        if (f.t_s > t_end - 5.0) e_after.push_back(e);
      }
    }
    check(std::isfinite(first_after) && first_after <= resume_bound_s,
          v->id + ": first estimate " + std::to_string(first_after) + " s after the restart (bound " +
              std::to_string(resume_bound_s) + " s)");
    // Exact resume: an offline tracker fed the samples up to the saved one,
    // then exactly the samples the restarted server answered, must give the
    // restarted server's answers.
    AttitudeSensorOptions so;
    so.gyro = SensorCatalog::builtin().find(v->spec.sensor_profile)->gyro;
    const auto topt = tracker_options_for(so, rate, TrackerOptions{});
    const auto& h = *v->spec.start;
    TerrainTracker replica(map, topt), nocrash(map, topt);
    replica.start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, v->spec.t0_s);
    nocrash.start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, v->spec.t0_s);
    auto sample = [&](std::size_t k) {
      const auto& r = v->readings[k];
      return AttitudeSample{r.t_s, r.pitch_deg, r.roll_deg, NAN};
    };
    for (long long k = 0; k <= last_saved && k < static_cast<long long>(v->readings.size()); ++k)
      replica.step(sample(static_cast<std::size_t>(k)));
    // As the server's checkpoint: the tracker saved without its guard's
    // particles and restored (the restore draws the guard anew).
    auto restored = TerrainTracker::restore(map, replica.snapshot(/*with_guard=*/false));
    check(restored.ok(), v->id + ": the replica's snapshot does not restore: " +
                             (restored.ok() ? std::string() : restored.error()));
    if (!restored.ok()) continue;
    TerrainTracker& replica_after = **restored;
    // The replica does with each answered sample what the server's session
    // does (VehicleSession::on_sample): a seq at or below the last one
    // (duplicate, checked first: after a restart a writer's history can
    // deliver old samples again) and a rate-limited sample (wall-clock token
    // bucket) are rejected before the tracker sees them; any other sample is
    // tracked. Verdict, reason and estimate must all agree.
    long long replica_last = last_saved;
    std::size_t compared = 0, differ = 0, stale = 0, rate_limited = 0;
    std::string first_difference;
    for (const Received& r : v->fixes) {
      if (r.at < t_restart || r.fix.seq >= v->readings.size()) continue;
      const std::string reason = client::reject_reason_name(r.fix.reason);
      std::uint8_t want_verdict = 0;
      std::string want_reason;
      if (static_cast<long long>(r.fix.seq) <= replica_last) {
        stale++;
        want_verdict = static_cast<std::uint8_t>(SampleVerdict::kRejectedTime);
        want_reason = "duplicate_seq";
      } else if (reason == "rate_exceeded") {
        rate_limited++;
        want_verdict = static_cast<std::uint8_t>(SampleVerdict::kRejectedInput);
        want_reason = reason;
      } else {
        replica_last = static_cast<long long>(r.fix.seq);
        const SampleVerdict sv = replica_after.step(sample(r.fix.seq));
        want_verdict = static_cast<std::uint8_t>(sv);
        want_reason = sv == SampleVerdict::kRejectedInput  ? "tracker_input"
                      : sv == SampleVerdict::kRejectedTime ? "time_not_increasing"
                                                           : "";
      }
      const TrackEstimate e = replica_after.estimate();
      compared++;
      if (r.fix.verdict != want_verdict || reason != want_reason || e.segment != r.fix.segment ||
          std::abs(e.s_m - r.fix.s_m) > 1e-9 * (1 + std::abs(e.s_m)) ||
          std::abs(e.v_mps - r.fix.v_mps) > 1e-9 * (1 + std::abs(e.v_mps))) {
        if (differ++ == 0)
          first_difference = " (first: seq " + std::to_string(r.fix.seq) + ", verdict " +
                             std::to_string(r.fix.verdict) + " '" + reason + "'; replica " +
                             std::to_string(want_verdict) + " '" + want_reason + "')";
      }
    }
    stale_total += stale;
    rate_limited_total += rate_limited;
    check(compared > 0 && differ == 0, v->id + ": " + std::to_string(differ) + " of " +
                                           std::to_string(compared) +
                                           " answers after the restart differ from the offline replica" +
                                           first_difference);
    gap_s.push_back(v->fixes.empty() || last_saved < 0 ? NAN : [&] {
      for (const Received& r : v->fixes)
        if (r.at >= t_restart && static_cast<long long>(r.fix.seq) > last_saved)
          return r.fix.t_s - v->readings[static_cast<std::size_t>(last_saved)].t_s;
      return static_cast<double>(NAN);
    }());
    // The drive's own difficulty: the same samples without any gap.
    std::vector<double> e_nocrash;
    for (std::size_t k = 0; k < std::min(end_k, v->readings.size()); ++k) {
      nocrash.step(sample(k));
      const TrackEstimate est = nocrash.estimate();
      bool wrong = false;
      if (v->readings[k].t_s > t_end - 5.0)
        e_nocrash.push_back(std::abs(along_road_error(map, v->drive, k, est.segment, est.s_m, &wrong)));
    }
    std::printf(
        "%s: samples lost %.2f s; %zu answers after the restart (%zu to old samples, %zu rate-limited), last "
        "seq %zu of %zu sent (received %.2f s after the restart); RMS error last 5 s %.2f m (without the crash "
        "%.2f m)\n",
        v->id.c_str(), gap_s.back(), v_post, stale, rate_limited, v_last_seq, end_k, v_last_at, rms(e_after),
        rms(e_nocrash));
    if (observer)
      std::printf("%s: observer connection: %zu answers after the restart, last seq %zu\n", v->id.c_str(),
                  v->observed_after, v->observed_last_seq);
    // Back within bounds: no worse than the bound, or than the same drive
    // without a crash plus 1 m where the tracker alone does worse.
    const double bound = std::max(error_bound_m, rms(e_nocrash) + 1.0);
    if (e_after.empty() || !(rms(e_after) <= bound)) {
      out_of_bound++;
      std::fprintf(stderr, "%s: RMS error over the last 5 s %.2f m, bound %.2f m (before the kill %.2f m)\n",
                   v->id.c_str(), rms(e_after), bound, rms(e_before));
    }
    resume_s.push_back(first_after);
    before_rms.push_back(rms(e_before));
    after_rms.push_back(rms(e_after));
  }
  // A vehicle may lose track over the samples it did not get (the replica
  // check above shows the tracker does the same offline): allow a few.
  check(static_cast<double>(out_of_bound) <= max_out_fraction * vehicles,
        std::to_string(out_of_bound) + " vehicles outside the error bound (at most " +
            std::to_string(static_cast<int>(max_out_fraction * vehicles)) + " allowed)");
  auto mx = [](const std::vector<double>& x) {
    double m = 0;
    for (double v : x) m = std::max(m, std::isfinite(v) ? v : INFINITY);
    return m;
  };
  std::sort(resume_s.begin(), resume_s.end());
  std::sort(gap_s.begin(), gap_s.end());
  std::printf(
      "%s server, %s fleet: %d vehicles; killed at sample %zu, restarted at %zu, ready after %.2f s; first "
      "estimate after the restart: median %.2f s, max %.2f s; samples missed per vehicle: median %.2f s, max "
      "%.2f s; "
      "answers %zu before, %zu after (%zu to old samples, %zu rate-limited); RMS error last 5 s before the kill max %.2f m, last 5 s of the run max "
      "%.2f m, "
      "%zu vehicles outside the bound -> %s\n",
      dds.c_str(), client_dds.c_str(), vehicles, kill_k, restart_k, restart_to_ready_s,
      resume_s.empty() ? NAN : resume_s[resume_s.size() / 2], mx(resume_s),
      gap_s.empty() ? NAN : gap_s[gap_s.size() / 2], mx(gap_s), pre, post, stale_total, rate_limited_total, mx(before_rms), mx(after_rms),
      out_of_bound, failures ? "FAIL" : "PASS");
  return failures ? 1 : 0;
}
