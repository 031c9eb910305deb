// Table-driven bad-input check over loopback DDS (docs/RELIABILITY.md, "Bad
// input"): starts terraloc-server (--server-dds), streams a reference vehicle
// through the client library (--client-dds) while every bad case runs on its
// own vehicle id through a raw client transport; then requires per case the
// reason in the answer, in the session status topic, in /api/sessions and in
// /metrics, a log line, and the reference vehicle's answers equal (exactly)
// to an offline TerrainTracker, i.e. undisturbed. Every wait is bounded.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "harness/harness.hpp"
#include "wire/endpoints.hpp"
#include "map/synth_network.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/drive_sim.hpp"
#include "track/terrain_tracker.hpp"
#include "track/tracking_run.hpp"

// After Eigen: <resolv.h> (via httplib) defines _res, an Eigen parameter name.
#include <httplib.h>

namespace {

using namespace terraloc;
using namespace terraloc::wire;
using Clock = std::chrono::steady_clock;
using harness::reap;
using harness::secs;
using nlohmann::json;

pid_t spawn_server(const std::string& bin, const std::string& dds, int domain, int port,
                   const std::string& log) {
  std::vector<std::string> args = {bin,
                                   "--dds",
                                   dds,
                                   "--domain",
                                   std::to_string(domain),
                                   "--http-port",
                                   std::to_string(port),
                                   "--inactivity-timeout",
                                   "60"};
  return harness::spawn(args, log, SIGTERM);
}

/// Everything a transport received, by vehicle id.
struct Inbox {
  std::mutex mu;
  std::condition_variable cv;
  std::map<std::string, std::vector<EstimateMsg>> estimates;
  std::map<std::string, SessionStatusMsg> status;
  std::vector<CommandAck> acks;

  template <typename Pred>
  bool wait(double timeout_s, Pred done) {
    std::unique_lock l(mu);
    return cv.wait_for(l, std::chrono::duration<double>(timeout_s), [&] { return done(); });
  }
  std::size_t count(const std::string& id, EstimateKind k) {  // caller holds mu
    std::size_t n = 0;
    for (const auto& e : estimates[id]) n += e.kind == k;
    return n;
  }
};

/// What one case expects the server to have done.
struct Expect {
  std::string reason;        ///< reject reason or open refusal name ("" none)
  std::size_t rejected = 0;  ///< samples rejected for `reason` (exact unless at_least)
  bool at_least = false;
  bool refusal = false;  ///< open refused, no session
  std::size_t gaps_bridged = 0, gaps_reinitialized = 0;
  bool gaps_checked = true;  ///< false: gaps are a side effect (the burst's dropped samples)
};

struct Case {
  std::string name;
  std::string where;                                      ///< how the case is produced
  std::function<std::size_t(const std::string& id)> act;  ///< returns answers expected
  Expect expect;
};

}  // namespace

int main(int argc, char** argv) {
  std::string server_bin, server_dds = "cyclone", client_dds = "cyclone", log = "server.log";
  int domain = 0, port = 0, ref_samples = 500;
  CLI::App app{
      "terraloc bad-input check: every bad case on its own vehicle, a reference vehicle undisturbed"};
  app.add_option("--server-bin", server_bin, "terraloc-server binary")->required();
  app.add_option("--server-dds", server_dds, "cyclone|fastdds");
  app.add_option("--client-dds", client_dds, "cyclone|fastdds");
  app.add_option("--domain", domain, "DDS domain id");
  app.add_option("--http-port", port, "server HTTP port on 127.0.0.1")->required();
  app.add_option("--ref-samples", ref_samples, "reference vehicle samples (100 Hz)");
  app.add_option("--server-log", log, "server log file");
  CLI11_PARSE(app, argc, argv);
  const auto t_start = Clock::now();
  std::atomic<int> failures{0};
  auto fail = [&](const std::string& what) {
    std::fprintf(stderr, "FAIL: %s\n", what.c_str());
    failures++;
  };

  // Arrange: the reference drive (client library) and a drive for the bad vehicles.
  const AttitudeMap map = default_map();
  auto road = perturbed_map(map, PerturbOptions{}, 77);
  if (!road) return std::fprintf(stderr, "road: %s\n", road.error().c_str()), 1;
  const double rate = 100.0;
  const SensorProfile* hg = SensorCatalog::builtin().find("HG1700");
  DriveOptions dopt;
  dopt.rate_hz = rate;
  dopt.duration_s = ref_samples / rate + 0.5;
  auto ref_drive = simulate_drive(*road, dopt, 4242);
  if (!ref_drive) return std::fprintf(stderr, "drive: %s\n", ref_drive.error().c_str()), 1;
  std::vector<client::AttitudeReading> ref_readings;
  {
    AttitudeSensorOptions so;
    so.gyro = hg->gyro;
    AttitudeSensor pitch(so, 1.0 / rate, 11), roll(so, 1.0 / rate, 12);
    for (int k = 0; k < ref_samples; ++k) {
      const TruthSample& t = ref_drive->samples[static_cast<std::size_t>(k)];
      client::AttitudeReading r;
      r.t_s = t.t_s;
      r.pitch_deg = pitch.measure(t.pitch_deg, t.pitch_rate_dps);
      if (std::isfinite(t.roll_deg)) r.roll_deg = roll.measure(t.roll_deg, t.roll_rate_dps);
      ref_readings.push_back(r);
    }
  }
  client::SessionSpec ref_spec;
  ref_spec.sensor_profile = "HG1700";
  ref_spec.rate_hz = rate;
  ref_spec.t0_s = ref_drive->samples.front().t_s - 1.0 / rate;
  {
    const TruthSample& t0 = ref_drive->samples.front();
    ref_spec.start = client::StartHint{t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0};
  }
  auto bad_drive = simulate_drive(map, dopt, 99);
  if (!bad_drive) return 1;
  const TruthSample& b0 = bad_drive->samples.front();

  const pid_t server = spawn_server(server_bin, server_dds, domain, port, log);
  if (server <= 0) return std::fprintf(stderr, "cannot start %s\n", server_bin.c_str()), 1;
  httplib::Client http("127.0.0.1", port);
  http.set_connection_timeout(2);
  http.set_read_timeout(5);
  {
    auto created = client::Connection::create(
        {client_dds, static_cast<std::uint32_t>(domain), std::chrono::seconds(20)});
    if (!created) {
      std::fprintf(stderr, "connect: %s\n", created.error().c_str());
      kill(server, SIGTERM);
      reap(server, 10);
      return 1;
    }
    const std::unique_ptr<client::Connection> conn = std::move(created).value();
    // The bad vehicles' raw transport and the operator's, on the client vendor.
    Inbox raw_in, op_in;
    TransportOptions to;
    to.vendor = *parse_vendor(client_dds);
    to.domain = static_cast<std::uint32_t>(domain);
    to.role = TransportRole::kClient;
    auto raw = make_vehicle_endpoint(to);
    raw->set_estimate_handler([&](std::vector<EstimateMsg>& b) {
      std::lock_guard l(raw_in.mu);
      for (auto& e : b) raw_in.estimates[e.vehicle_id].push_back(e);
      raw_in.cv.notify_all();
    });
    to.role = TransportRole::kOperator;
    auto op = make_operator_endpoint(to);
    op->set_status_handler([&](std::vector<SessionStatusMsg>& b) {
      std::lock_guard l(op_in.mu);
      for (auto& s : b) op_in.status[s.vehicle_id] = s;
      op_in.cv.notify_all();
    });
    op->set_ack_handler([&](std::vector<CommandAck>& b) {
      std::lock_guard l(op_in.mu);
      for (auto& a : b) op_in.acks.push_back(a);
      op_in.cv.notify_all();
    });
    Status started = raw->start();
    if (started) started = op->start();
    if (!started) return std::fprintf(stderr, "transport: %s\n", started.error().c_str()), 1;
    if (!raw->wait_matched(std::chrono::seconds(20)) || !op->wait_matched(std::chrono::seconds(20)))
      fail("raw or operator transport did not match the server");

    // Reference vehicle: streams at 100 Hz on its own thread the whole time.
    client::VehicleClient ref(*conn, "ref-vehicle-0001");
    std::mutex ref_mu;
    std::vector<client::PositionFix> ref_fixes;
    ref.on_fix([&](const client::PositionFix& f) {
      std::lock_guard l(ref_mu);
      ref_fixes.push_back(f);
    });
    if (const Status st = ref.open(ref_spec, std::chrono::seconds(10)); !st)
      fail("reference open: " + st.error());
    std::thread ref_thread([&] {
      const auto t0 = Clock::now();
      for (int k = 0; k < ref_samples; ++k) {
        if (!ref.publish(ref_readings[static_cast<std::size_t>(k)])) fail("reference publish");
        std::this_thread::sleep_until(t0 + std::chrono::duration<double>((k + 1) / rate));
      }
    });

    // Helpers for the bad vehicles.
    auto open_msg = [&](const std::string& id) {
      ControlMsg o;
      o.vehicle_id = id;
      o.sensor_profile = "HG1700";
      o.rate_hz = rate;
      o.t0_s = b0.t_s - 1.0 / rate;
      o.hint = PositionHint{b0.segment, b0.s_m, 2.0, b0.v_mps, 1.0};
      return o;
    };
    auto sample = [&](const std::string& id, std::size_t k) {
      const TruthSample& t = bad_drive->samples[k];
      SampleMsg m;
      m.vehicle_id = id;
      m.seq = k;
      m.t_s = t.t_s;
      m.pitch_deg = t.pitch_deg;
      m.has_roll = std::isfinite(t.roll_deg);
      m.roll_deg = m.has_roll ? t.roll_deg : 0.0;
      return m;
    };
    auto opened = [&](const std::string& id, std::size_t n) {
      return raw_in.wait(10, [&] { return raw_in.count(id, EstimateKind::kOpened) >= n; });
    };
    auto open_and_wait = [&](const ControlMsg& o) {
      for (int i = 0; i < 20; ++i) {  // re-send like the client library (the first may precede the match)
        raw->publish(o);
        if (raw_in.wait(0.5, [&] {
              return raw_in.count(o.vehicle_id, EstimateKind::kOpened) +
                         raw_in.count(o.vehicle_id, EstimateKind::kRefused) >
                     0;
            }))
          return true;
      }
      return false;
    };
    // Clean samples 0..9, then `bad` (built from sample 10), then clean 11..19.
    auto one_bad = [&](std::function<void(SampleMsg&, const SampleMsg& prev)> make) {
      return [&, make](const std::string& id) -> std::size_t {
        if (!open_and_wait(open_msg(id))) fail(id + ": no open ack");
        for (std::size_t k = 0; k < 10; ++k) raw->publish(sample(id, k));
        SampleMsg bad = sample(id, 10);
        make(bad, sample(id, 9));
        raw->publish(bad);
        for (std::size_t k = 11; k < 20; ++k) raw->publish(sample(id, k));
        return 20;
      };
    };
    // Clean samples 0..9, then `gap_s` without samples, then 10..19 shifted by the gap.
    auto gap_case = [&](double gap_s) {
      return [&, gap_s](const std::string& id) -> std::size_t {
        if (!open_and_wait(open_msg(id))) fail(id + ": no open ack");
        for (std::size_t k = 0; k < 20; ++k) {
          SampleMsg m = sample(id, k);
          if (k >= 10) m.t_s += gap_s;
          raw->publish(m);
        }
        return 20;
      };
    };
    auto refused_open = [&](std::function<void(ControlMsg&)> make) {
      return [&, make](const std::string& id) -> std::size_t {
        ControlMsg o = open_msg(id);
        make(o);
        if (!open_and_wait(o)) fail(id + ": no answer to the open");
        return 0;
      };
    };

    const std::vector<Case> cases = {
        {"nan_pitch",
         "sample pitch = NaN",
         one_bad([](SampleMsg& m, const SampleMsg&) { m.pitch_deg = NAN; }),
         {"non_finite_pitch", 1}},
        {"inf_roll",
         "sample roll = +Inf",
         one_bad([](SampleMsg& m, const SampleMsg&) {
           m.has_roll = true;
           m.roll_deg = INFINITY;
         }),
         {"non_finite_roll", 1}},
        {"pitch_75deg",
         "sample pitch = 75 deg (bound 30)",
         one_bad([](SampleMsg& m, const SampleMsg&) { m.pitch_deg = 75; }),
         {"pitch_out_of_range", 1}},
        {"roll_120deg",
         "sample roll = 120 deg (bound 45)",
         one_bad([](SampleMsg& m, const SampleMsg&) {
           m.has_roll = true;
           m.roll_deg = 120;
         }),
         {"roll_out_of_range", 1}},
        {"negative_speed",
         "odometer speed = -5 m/s",
         one_bad([](SampleMsg& m, const SampleMsg&) {
           m.has_speed = true;
           m.speed_mps = -5;
         }),
         {"bad_speed", 1}},
        {"time_backwards",
         "t_s 1 s before the previous sample",
         one_bad([](SampleMsg& m, const SampleMsg& p) { m.t_s = p.t_s - 1.0; }),
         {"time_not_increasing", 1}},
        {"duplicate_seq",
         "the previous sample written again",
         one_bad([](SampleMsg& m, const SampleMsg& p) { m = p; }),
         {"duplicate_seq", 1}},
        {"gap_3s", "3 s without samples (max_gap_s 30)", gap_case(3.0), {"", 0, false, false, 1, 0}},
        {"gap_2h", "2 h without samples", gap_case(7200.0), {"", 0, false, false, 0, 1}},
        {"burst_10x",
         "400 samples at once (t 10 ms apart), declared 10 Hz",
         [&](const std::string& id) -> std::size_t {
           ControlMsg o = open_msg(id);
           o.rate_hz = 10;
           if (!open_and_wait(o)) fail(id + ": no open ack");
           for (std::size_t k = 0; k < 400; ++k) {
             SampleMsg m = sample(id, 0);
             m.seq = k;
             m.t_s = b0.t_s + 0.01 * static_cast<double>(k);  // 4 s in all: no gap > max_gap_s
             raw->publish(m);
           }
           return 400;
         },
         {"rate_exceeded", 250, true, false, 0, 0, false}},
        {"unknown_profile",
         "open with sensor_profile 'NoSuchGyro'",
         refused_open([](ControlMsg& o) { o.sensor_profile = "NoSuchGyro"; }),
         {"unknown_sensor_profile", 0, false, true}},
        {"rate_zero",
         "open with rate_hz = 0",
         refused_open([](ControlMsg& o) { o.rate_hz = 0; }),
         {"bad_rate", 0, false, true}},
        {"hint_off_map",
         "open with hint segment 99999",
         refused_open([](ControlMsg& o) { o.hint->segment = 99999; }),
         {"bad_position_hint", 0, false, true}},
        {"reopen_identical",
         "the same open again after 10 samples",
         [&](const std::string& id) -> std::size_t {
           const ControlMsg o = open_msg(id);
           if (!open_and_wait(o)) fail(id + ": no open ack");
           for (std::size_t k = 0; k < 10; ++k) raw->publish(sample(id, k));
           raw->publish(o);
           if (!opened(id, 2)) fail(id + ": identical re-open not acknowledged");
           for (std::size_t k = 10; k < 20; ++k) raw->publish(sample(id, k));
           return 20;
         },
         {"", 0}},
        {"reopen_conflicting",
         "open with another profile while open",
         [&](const std::string& id) -> std::size_t {
           if (!open_and_wait(open_msg(id))) fail(id + ": no open ack");
           for (std::size_t k = 0; k < 10; ++k) raw->publish(sample(id, k));
           ControlMsg other = open_msg(id);
           other.sensor_profile = "Landmark30";
           raw->publish(other);
           if (!raw_in.wait(10, [&] { return raw_in.count(id, EstimateKind::kRefused) >= 1; }))
             fail(id + ": conflicting re-open not refused");
           for (std::size_t k = 10; k < 20; ++k) raw->publish(sample(id, k));
           return 20;
         },
         {"already_open", 0, false, true}},
    };

    std::printf("%-20s %-58s %s\n", "case", "input", "expected");
    std::vector<std::size_t> expected_answers;
    for (const Case& c : cases) {
      const std::string id = "bad-" + c.name;
      expected_answers.push_back(c.act(id));
      std::printf("%-20s %-58s %s\n", c.name.c_str(), c.where.c_str(),
                  c.expect.reason.empty() ? "(no rejection)" : c.expect.reason.c_str());
    }

    // Ids the DDS reader would drop unseen: the client library refuses them.
    for (const std::string& id : {std::string(33, 'L'), std::string()}) {
      client::VehicleClient v(*conn, id);
      const Status attempt = v.open(ref_spec, std::chrono::seconds(2));
      if (attempt) fail("open with a bad id succeeded");
      const std::string& w = attempt.error();
      const bool says = w.find(id.empty() ? "empty" : "33 bytes") != std::string::npos;
      if (!says) fail("bad-id open error does not name the problem: " + w);
      if (v.publish(ref_readings[0]) || v.last_error().empty()) fail("publish with a bad id was not refused");
      std::printf("%-20s %-58s refused by the client library: %s\n", id.empty() ? "empty_id" : "id_33_chars",
                  id.empty() ? "vehicle id ''" : "vehicle id of 33 bytes", w.c_str());
    }
    // A vehicle id that would forge a log line: the client library refuses
    // it; sent raw anyway, the server drops its messages (bad_vehicle_id) and
    // logs the id escaped, on one line (checked in the log below).
    const std::string forged = "a\n[critical] FORGED";
    {
      client::VehicleClient v(*conn, forged);
      const Status attempt = v.open(ref_spec, std::chrono::seconds(2));
      if (attempt) fail("open with a control-byte id succeeded");
      const std::string& w = attempt.error();
      if (w.find("control character") == std::string::npos) fail("control-byte id error does not name it: " + w);
      for (int i = 0; i < 3; ++i) raw->publish(open_msg(forged));
      for (std::size_t k = 0; k < 5; ++k) raw->publish(sample(forged, k));
      std::printf("%-20s %-58s refused by the client library: %s\n", "forged_id", "vehicle id 'a\\n[critical] FORGED'",
                  w.c_str());
    }
    // A command for a session that does not exist.
    {
      CommandMsg cmd;
      cmd.request_id = 4711;
      cmd.vehicle_id = "bad-nobody";
      cmd.kind = CommandKind::kClose;
      std::optional<CommandAck> ack;
      for (int i = 0; i < 10 && !ack; ++i) {
        op->publish(cmd);
        op_in.wait(1.0, [&] {
          for (const auto& a : op_in.acks)
            if (a.request_id == 4711) ack = a;
          return ack.has_value();
        });
      }
      if (!ack || ack->ok || ack->error.find("unknown vehicle") == std::string::npos)
        fail("command for an unknown session: " + (ack ? ack->error : std::string("no ack")));
      std::printf("%-20s %-58s ack ok=false: %s\n", "command_unknown", "close for 'bad-nobody'",
                  ack ? ack->error.c_str() : "-");
    }
    ref_thread.join();

    // Assert, per case: every sample answered, the reason in the answer.
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const Case& c = cases[i];
      const std::string id = "bad-" + c.name;
      const std::size_t n = expected_answers[i];
      if (!raw_in.wait(20, [&] { return raw_in.count(id, EstimateKind::kAnswer) >= n; }))
        fail(id + ": not every sample answered");
      std::lock_guard l(raw_in.mu);
      std::size_t with_reason = 0, other_reason = 0;
      std::optional<EstimateMsg> refusal;
      for (const auto& e : raw_in.estimates[id]) {
        if (e.kind == EstimateKind::kRefused) refusal = e;
        if (e.kind != EstimateKind::kAnswer) continue;
        if (e.reason == 0) continue;
        if (reject_reason_name(e.reason) == c.expect.reason)
          with_reason++;
        else
          other_reason++;
      }
      if (c.expect.refusal) {
        if (!refusal || open_refusal_name(refusal->reason) != c.expect.reason)
          fail(id + ": expected refusal " + c.expect.reason + ", got " +
               (refusal ? std::string(open_refusal_name(refusal->reason)) : std::string("none")));
      } else if (other_reason > 0 ||
                 (c.expect.at_least ? with_reason < c.expect.rejected : with_reason != c.expect.rejected)) {
        fail(id + ": " + std::to_string(with_reason) + " answers with reason '" + c.expect.reason + "', " +
             std::to_string(other_reason) + " with another");
      }
      if (c.name == "gap_2h") {
        const auto& es = raw_in.estimates[id];
        bool reinit_seen = false;
        for (const auto& e : es)
          if (e.kind == EstimateKind::kAnswer && e.seq == 10)
            reinit_seen = e.status == static_cast<std::uint8_t>(TrackStatus::kInitializing);
        if (!reinit_seen) fail(id + ": the answer after a 2 h gap is not 'initializing'");
      }
    }

    // The session status topic, /api/sessions, /metrics, the log.
    auto bad_sample_case = [](const Case& c) { return !c.expect.refusal && !c.expect.reason.empty(); };
    const bool status_ok = op_in.wait(12, [&] {
      for (const Case& c : cases) {
        auto it = op_in.status.find("bad-" + c.name);
        if (bad_sample_case(c) && (it == op_in.status.end() ||
                                   reject_reason_name(it->second.last_reject_reason) != c.expect.reason))
          return false;
        if (c.expect.gaps_bridged + c.expect.gaps_reinitialized > 0 &&
            (it == op_in.status.end() || it->second.gaps_bridged != c.expect.gaps_bridged ||
             it->second.gaps_reinitialized != c.expect.gaps_reinitialized))
          return false;
      }
      return true;
    });
    if (!status_ok) fail("session status topic does not show every case's last reject reason");
    {
      std::lock_guard l(op_in.mu);
      for (const Case& c : cases) {
        auto it = op_in.status.find("bad-" + c.name);
        if (c.expect.refusal && c.expect.reason != "already_open") {
          if (it != op_in.status.end() && it->second.open)
            fail("bad-" + c.name + ": refused open has a session");
          continue;
        }
        if (it == op_in.status.end()) {
          fail("bad-" + c.name + ": no session status");
          continue;
        }
        const SessionStatusMsg& s = it->second;
        if (bad_sample_case(c)) {
          std::uint64_t n = 0;
          for (std::size_t r = 0; r < s.rejected_by_reason.size(); ++r)
            if (reject_reason_name(static_cast<std::uint8_t>(r + 1)) == c.expect.reason)
              n = s.rejected_by_reason[r];
          if (c.expect.at_least ? n < c.expect.rejected : n != c.expect.rejected)
            fail("bad-" + c.name + ": status rejected_by_reason = " + std::to_string(n));
        }
        if (c.expect.gaps_checked &&
            (s.gaps_reinitialized != c.expect.gaps_reinitialized || s.gaps_bridged != c.expect.gaps_bridged))
          fail("bad-" + c.name + ": status gaps bridged/reinitialized = " + std::to_string(s.gaps_bridged) +
               "/" + std::to_string(s.gaps_reinitialized));
      }
    }
    for (const Case& c : cases) {
      if (!bad_sample_case(c)) continue;
      auto res = http.Get("/api/sessions/bad-" + c.name);
      if (!res || res->status != 200) {
        fail("/api/sessions/bad-" + c.name + " not served");
        continue;
      }
      const json j = json::parse(res->body, nullptr, false);
      if (j.is_discarded() || j["samples"]["last_reject_reason"] != c.expect.reason ||
          j["samples"]["rejected_by_reason"][c.expect.reason].get<std::size_t>() < c.expect.rejected)
        fail("/api/sessions/bad-" + c.name + ": " + res->body.substr(0, 300));
    }
    if (auto r = http.Get("/api/sessions/" + std::string(33, 'L')); !r || r->status != 404)
      fail("a 33-character id has a session");
    auto metrics = http.Get("/metrics");
    std::map<std::string, double> mv;
    if (!metrics || metrics->status != 200) {
      fail("/metrics not served");
    } else {
      std::istringstream is(metrics->body);
      for (std::string line; std::getline(is, line);) {
        if (line.empty() || line[0] == '#') continue;
        const auto sp = line.rfind(' ');
        mv[line.substr(0, sp)] = std::stod(line.substr(sp + 1));
      }
    }
    auto metric_is = [&](const std::string& key, double want, bool at_least) {
      const double got = mv.count(key) ? mv[key] : -1;
      if (at_least ? got < want : got != want)
        fail(key + " = " + std::to_string(got) + ", want " + std::to_string(want));
    };
    for (const Case& c : cases) {
      if (c.expect.reason.empty()) continue;
      if (c.expect.refusal)
        metric_is("terraloc_opens_refused_total{reason=\"" + c.expect.reason + "\"}", 1, false);
      else
        metric_is("terraloc_samples_rejected_total{reason=\"" + c.expect.reason + "\"}",
                  static_cast<double>(c.expect.rejected), c.expect.at_least);
    }
    metric_is("terraloc_sample_gaps_total{policy=\"bridged\"}", 1, true);
    metric_is("terraloc_sample_gaps_total{policy=\"reinitialized\"}", 1, false);
    metric_is("terraloc_commands_refused_total{reason=\"unknown_vehicle\"}", 1, true);
    metric_is("terraloc_messages_dropped_total{reason=\"bad_vehicle_id\"}", 1, true);  // forged_id

    // The reference vehicle: every sample answered, equal to the offline tracker.
    if (!ref.wait_for_fixes(static_cast<std::size_t>(ref_samples), std::chrono::seconds(20)))
      fail("reference vehicle: not every sample answered");
    {
      AttitudeSensorOptions so;
      so.gyro = hg->gyro;
      TerrainTracker offline(map, tracker_options_for(so, rate, TrackerOptions{}));
      const auto& h = *ref_spec.start;
      offline.start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, ref_spec.t0_s);
      std::lock_guard l(ref_mu);
      std::size_t mismatched = 0;
      if (ref_fixes.size() != ref_readings.size()) fail("reference: answer count");
      for (std::size_t k = 0; k < ref_fixes.size() && k < ref_readings.size(); ++k) {
        AttitudeSample z;
        z.t_s = ref_readings[k].t_s;
        z.pitch_deg = ref_readings[k].pitch_deg;
        z.roll_deg = ref_readings[k].roll_deg;
        const SampleVerdict v = offline.step(z);
        const TrackEstimate e = offline.estimate();
        const client::PositionFix& f = ref_fixes[k];
        if (f.seq != k || f.verdict != static_cast<std::uint8_t>(v) || f.reason != 0 ||
            f.segment != e.segment || f.s_m != e.s_m || f.sigma_s_m != e.sigma_s_m || f.v_mps != e.v_mps ||
            f.nis != e.nis)
          mismatched++;
      }
      if (mismatched)
        fail("reference vehicle: " + std::to_string(mismatched) + " answers differ from the offline tracker");
      std::printf("reference vehicle: %zu answers, %zu differ from the offline tracker\n", ref_fixes.size(),
                  mismatched);
    }
    if (auto r = http.Get("/healthz"); !r || r->status != 200) fail("server not healthy after the run");
    ref.close();
    raw->stop();
    op->stop();
  }
  kill(server, SIGTERM);
  const int rc = reap(server, 15);
  if (rc != 0) fail("server exit status " + std::to_string(rc));

  // One warning line per session and reason (the burst sent ~300 rejections).
  std::ifstream lf(log);
  std::stringstream ls;
  ls << lf.rdbuf();
  const std::string text = ls.str();
  auto lines_with = [&](const std::string& a, const std::string& b) {
    std::size_t n = 0;
    std::istringstream is(text);
    for (std::string line; std::getline(is, line);)
      n += line.find(a) != std::string::npos && line.find(b) != std::string::npos;
    return n;
  };
  if (lines_with("bad-burst_10x", "rate_exceeded") != 1)
    fail("burst: expected exactly one rate_exceeded log line");
  if (lines_with("bad-nan_pitch", "non_finite_pitch") != 1) fail("nan_pitch: no log line");
  if (lines_with("bad-unknown_profile", "unknown_sensor_profile") != 1) fail("unknown_profile: no log line");
  if (lines_with("bad-gap_2h", "re-initialized") != 1) fail("gap_2h: no log line");
  // forged_id: no line starts with the forged text; the id appears escaped.
  if (text.rfind("[critical] FORGED", 0) == 0 || text.find("\n[critical] FORGED") != std::string::npos)
    fail("forged_id: the server log holds a forged line");
  if (lines_with("a\\n[critical] FORGED", "") < 1) fail("forged_id: the dropped id is not logged escaped");
  std::printf("%s server <-> %s clients: %d failures, %.1f s -> %s\n", server_dds.c_str(), client_dds.c_str(),
              failures.load(), secs(t_start), failures ? "FAIL" : "PASS");
  return failures ? 1 : 0;
}
