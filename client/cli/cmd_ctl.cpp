// `terraloc ctl`: operator commands. Sessions are read from the server's
// transient-local session-status topic and steered with session commands
// (acknowledged) over DDS; `server info` reads the server's HTTP /api/server.
#include <fmt/format.h>
#include <httplib.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "cli/commands.hpp"
#include "cli/security_options.hpp"
#include "wire/endpoints.hpp"

namespace terraloc::cli {
namespace {

using namespace terraloc::wire;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

const char* kStatusNames[] = {"initializing", "tracking", "uncertain", "lost"};

struct CtlArgs {
  std::string dds = "cyclone";
  int domain = 0;
  std::string url = "http://127.0.0.1:8642";
  double timeout_s = 5.0;
  double listen_s = 0.7;  ///< listen to the status topic at least this long after the first match
  bool json = false;
  std::string status_filter;
  std::string id;
  std::uint32_t segment = 0;
  double s_m = 0.0, sigma_m = 5.0, v_mps = 0.0, sigma_v_mps = 2.0, rate_hz = 0.0;
  std::uint64_t seed = 1;
  SecurityArgs security;
};

std::unique_ptr<OperatorEndpoint> connect(const CtlArgs& a) {
  const auto v = parse_vendor(a.dds);
  if (!v) throw std::runtime_error("--dds must be cyclone or fastdds");
  TransportOptions o;
  o.vendor = *v;
  o.domain = static_cast<std::uint32_t>(a.domain);
  const client::SecurityOptions s = security_files(a.security);
  o.security = {s.identity_ca,    s.identity_certificate, s.private_key,
                s.permissions_ca, s.governance,           s.permissions};
  return make_operator_endpoint(o);
}

/// Latest status per vehicle from the transient-local topic (open sessions
/// only), across every server on the domain: kept per (vehicle, server) so a
/// hand-over's "closed here" from the old server does not hide the new one's.
std::vector<SessionStatusMsg> read_sessions(const CtlArgs& a) {
  auto t = connect(a);
  std::mutex mu;
  std::map<std::pair<std::string, std::string>, SessionStatusMsg> latest;
  auto last_rx = Clock::now();
  t->set_status_handler([&](std::vector<SessionStatusMsg>& batch) {
    std::lock_guard l(mu);
    for (auto& m : batch) latest[{m.vehicle_id, m.server_id}] = m;
    last_rx = Clock::now();
  });
  if (const Status st = t->start(); !st) throw std::runtime_error(st.error());
  const auto timeout = std::chrono::milliseconds(static_cast<long>(a.timeout_s * 1000));
  if (!t->wait_matched(timeout)) throw std::runtime_error("no terraloc-server found on this domain");
  // Late-joiner delivery follows the match; stop once it has been quiet 500 ms.
  const auto matched = Clock::now();
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::lock_guard l(mu);
    const auto now = Clock::now();
    if (now - matched > std::chrono::milliseconds(static_cast<long>(a.listen_s * 1000)) &&
        now - last_rx > std::chrono::milliseconds(500))
      break;
    if (now - matched > timeout) break;
  }
  t->stop();
  std::vector<SessionStatusMsg> out;
  for (auto& [id, m] : latest)
    if (m.open) out.push_back(m);
  return out;
}

std::string status_name(std::uint8_t s) { return s < 4 ? kStatusNames[s] : "?"; }

/// {reason name: count} for the non-zero per-reason counts.
json rejected_by_reason(const SessionStatusMsg& m) {
  json o = json::object();
  for (std::size_t i = 0; i < m.rejected_by_reason.size(); ++i)
    if (m.rejected_by_reason[i] > 0)
      o[std::string(reject_reason_name(static_cast<std::uint8_t>(i + 1)))] = m.rejected_by_reason[i];
  return o;
}

json to_json(const SessionStatusMsg& m) {
  const bool placed = m.segment != kNoSegmentId;
  return json{{"vehicle_id", m.vehicle_id},
              {"server_id", m.server_id},
              {"sensor_profile", m.sensor_profile},
              {"status", status_name(m.status)},
              {"segment", placed ? json(m.segment) : json(nullptr)},
              {"s_m", placed ? json(m.s_m) : json(nullptr)},
              {"sigma_s_m", placed ? json(m.sigma_s_m) : json(nullptr)},
              {"v_mps", m.v_mps},
              {"samples", m.samples},
              {"accepted", m.accepted},
              {"gated", m.gated},
              {"rejected", m.rejected},
              {"last_sample_t_s", m.last_sample_t_s},
              {"estimate_latency_s", m.estimate_latency_s},
              {"estimate_rate_hz", m.estimate_rate_hz},
              {"rejected_by_reason", rejected_by_reason(m)},
              {"last_reject_reason", m.last_reject_reason == 0
                                         ? json(nullptr)
                                         : json(std::string(reject_reason_name(m.last_reject_reason)))},
              {"gaps_bridged", m.gaps_bridged},
              {"gaps_reinitialized", m.gaps_reinitialized}};
}

void print_table(const std::vector<SessionStatusMsg>& rows) {
  fmt::print("{:<20} {:<12} {:<12} {:>7} {:>9} {:>7} {:>9} {:>8} {:>10} {}\n", "VEHICLE", "SENSOR", "STATUS",
             "SEGMENT", "S_M", "SIGMA_M", "ACCEPTED", "REJECTED", "LATENCY_US", "SERVER");
  for (const auto& m : rows) {
    const bool placed = m.segment != kNoSegmentId;
    fmt::print("{:<20} {:<12} {:<12} {:>7} {:>9} {:>7} {:>9} {:>8} {:>10.0f} {}\n", m.vehicle_id,
               m.sensor_profile, status_name(m.status), placed ? std::to_string(m.segment) : "-",
               placed ? fmt::format("{:.1f}", m.s_m) : "-", placed ? fmt::format("{:.2f}", m.sigma_s_m) : "-",
               m.accepted, m.rejected, m.estimate_latency_s * 1e6, m.server_id);
  }
}

int cmd_list(const CtlArgs& a) {
  std::vector<SessionStatusMsg> rows;
  for (auto& m : read_sessions(a))
    if (a.status_filter.empty() || status_name(m.status) == a.status_filter) rows.push_back(m);
  if (a.json) {
    json arr = json::array();
    for (const auto& m : rows) arr.push_back(to_json(m));
    fmt::print("{}\n", json{{"count", rows.size()}, {"sessions", arr}}.dump(2, ' ', false, json::error_handler_t::replace));
  } else {
    print_table(rows);
  }
  return 0;
}

int cmd_show(const CtlArgs& a) {
  for (auto& m : read_sessions(a)) {
    if (m.vehicle_id != a.id) continue;
    const json j = to_json(m);
    if (a.json) {
      fmt::print("{}\n", j.dump(2, ' ', false, json::error_handler_t::replace));
    } else {
      for (const auto& [k, v] : j.items())
        fmt::print("{:<20} {}\n", k, v.is_string() ? v.get<std::string>() : v.dump());
    }
    return 0;
  }
  fmt::print(stderr, "terraloc ctl: no open session for '{}'\n", a.id);
  return 1;
}

int send_command(const CtlArgs& a, CommandMsg cmd) {
  auto t = connect(a);
  cmd.vehicle_id = a.id;
  cmd.request_id = (static_cast<std::uint64_t>(getpid()) << 32) |
                   static_cast<std::uint64_t>(Clock::now().time_since_epoch().count() & 0xFFFFFFFF);
  std::mutex mu;
  std::condition_variable cv;
  std::optional<CommandAck> ack;
  t->set_ack_handler([&](std::vector<CommandAck>& batch) {
    std::lock_guard l(mu);
    for (auto& m : batch)
      if (m.request_id == cmd.request_id) ack = m;
    cv.notify_all();
  });
  if (const Status st = t->start(); !st) throw std::runtime_error(st.error());
  const auto timeout = std::chrono::milliseconds(static_cast<long>(a.timeout_s * 1000));
  if (!t->wait_matched(timeout)) throw std::runtime_error("no terraloc-server found on this domain");
  if (!t->publish(cmd)) throw std::runtime_error("command write failed (vehicle id too long?)");
  {
    std::unique_lock l(mu);
    cv.wait_for(l, timeout, [&] { return ack.has_value(); });
  }
  t->stop();
  if (!ack) {
    fmt::print(stderr, "terraloc ctl: no acknowledgement within {} s\n", a.timeout_s);
    return 2;
  }
  if (a.json)
    fmt::print("{}\n", json{{"vehicle_id", ack->vehicle_id},
                            {"request_id", ack->request_id},
                            {"ok", ack->ok},
                            {"error", ack->error}}
                           .dump());
  else if (ack->ok)
    fmt::print("{}: ok\n", ack->vehicle_id);
  if (!ack->ok) fmt::print(stderr, "terraloc ctl: {}: {}\n", ack->vehicle_id, ack->error);
  return ack->ok ? 0 : 1;
}

int cmd_server_info(const CtlArgs& a) {
  httplib::Client c(a.url);
  c.set_connection_timeout(static_cast<time_t>(a.timeout_s), 0);
  auto res = c.Get("/api/server");
  if (!res || res->status != 200) {
    fmt::print(stderr, "terraloc ctl: cannot read {}/api/server\n", a.url);
    return 1;
  }
  const json j = json::parse(res->body);
  if (a.json) {
    fmt::print("{}\n", j.dump(2));
    return 0;
  }
  fmt::print(
      "server     {}\nversion    {}\ndds        {} domain {}\nmap        {} ({} segments, {:.1f} km)\n"
      "uptime     {:.0f} s\nsessions   {}\n",
      j.value("server_id", ""), j.value("version", ""), j.value("dds_vendor", ""), j.value("dds_domain", 0),
      j.value("map", ""), j.value("map_segments", 0), j.value("map_length_m", 0.0) / 1000.0,
      j.value("uptime_s", 0.0), j.value("sessions", 0));
  return 0;
}

int exit_code_reporting_errors(const std::function<int()>& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    fmt::print(stderr, "terraloc ctl: {}\n", e.what());
    return 1;
  }
}

}  // namespace

void register_ctl(CLI::App& app) {
  auto a = std::make_shared<CtlArgs>();
  auto* ctl =
      app.add_subcommand("ctl", "Operator commands: list, inspect and steer sessions of a terraloc-server");
  ctl->require_subcommand(1);
  ctl->add_option("--dds", a->dds, "DDS implementation: cyclone|fastdds")->capture_default_str();
  ctl->add_option("--domain", a->domain, "DDS domain id")->capture_default_str();
  add_security_options(ctl, a->security, "operator");
  ctl->add_option("--url", a->url, "Server HTTP endpoint (server info)")->capture_default_str();
  ctl->add_option("--timeout", a->timeout_s, "Wait this long for the server [s]")->capture_default_str();
  ctl->add_option("--listen", a->listen_s,
                  "sessions list/show: read session status at least this long after the first server matched "
                  "[s] (several servers, e.g. sharded: 3, so every server is discovered)")
      ->capture_default_str();
  auto exit_with = [](int rc) {
    if (rc != 0) throw CLI::RuntimeError(rc);
  };

  auto* sessions = ctl->add_subcommand("sessions", "Sessions of the server");
  sessions->require_subcommand(1);
  auto* list = sessions->add_subcommand("list", "Open sessions (aligned table, or --json)");
  list->add_option("--status", a->status_filter, "Only this status: initializing|tracking|uncertain|lost");
  list->add_flag("--json", a->json, "JSON: {count, sessions:[...]}");
  list->callback([a, exit_with] { exit_with(exit_code_reporting_errors([&] { return cmd_list(*a); })); });

  auto* show = sessions->add_subcommand("show", "One session");
  show->add_option("ID", a->id, "Vehicle id")->required();
  show->add_flag("--json", a->json, "JSON object");
  show->callback([a, exit_with] { exit_with(exit_code_reporting_errors([&] { return cmd_show(*a); })); });

  auto* reset = sessions->add_subcommand("reset", "Restart a session's tracker at a known position");
  reset->add_option("ID", a->id, "Vehicle id")->required();
  reset->add_option("--segment", a->segment, "Segment id")->required();
  reset->add_option("--s", a->s_m, "Distance along the segment [m]")->required();
  reset->add_option("--sigma", a->sigma_m, "Position uncertainty [m]")->capture_default_str();
  reset->add_option("--v", a->v_mps, "Speed [m/s], 0..100")->capture_default_str();
  reset->add_option("--sigma-v", a->sigma_v_mps, "Speed uncertainty [m/s]")->capture_default_str();
  reset->add_flag("--json", a->json, "JSON acknowledgement");
  reset->callback([a, exit_with] {
    CommandMsg c;
    c.kind = CommandKind::kReset;
    c.hint = PositionHint{a->segment, a->s_m, a->sigma_m, a->v_mps, a->sigma_v_mps};
    // The physical bounds, checked here too (the server checks them and the
    // segment's length again): a clear error instead of a round trip.
    if (const auto bad = hint_value_problem(c.hint)) {
      fmt::print(stderr, "terraloc ctl: reset not sent: {}\n", *bad);
      exit_with(2);
    }
    exit_with(exit_code_reporting_errors([&] { return send_command(*a, c); }));
  });

  auto* reinit = sessions->add_subcommand("reinit", "Re-initialize a session (network-wide particle search)");
  reinit->add_option("ID", a->id, "Vehicle id")->required();
  reinit->add_option("--seed", a->seed, "Particle filter seed")->capture_default_str();
  reinit->add_flag("--json", a->json, "JSON acknowledgement");
  reinit->callback([a, exit_with] {
    CommandMsg c;
    c.kind = CommandKind::kReinitialize;
    c.seed = a->seed;
    exit_with(exit_code_reporting_errors([&] { return send_command(*a, c); }));
  });

  auto* close = sessions->add_subcommand("close", "Close a session");
  close->add_option("ID", a->id, "Vehicle id")->required();
  close->add_flag("--json", a->json, "JSON acknowledgement");
  close->callback([a, exit_with] {
    CommandMsg c;
    c.kind = CommandKind::kClose;
    exit_with(exit_code_reporting_errors([&] { return send_command(*a, c); }));
  });

  auto* rate = sessions->add_subcommand("rate", "Set a session's estimate rate (0: every sample)");
  rate->add_option("ID", a->id, "Vehicle id")->required();
  rate->add_option("HZ", a->rate_hz, "Estimates per second")->required();
  rate->add_flag("--json", a->json, "JSON acknowledgement");
  rate->callback([a, exit_with] {
    CommandMsg c;
    c.kind = CommandKind::kSetEstimateRate;
    c.rate_hz = a->rate_hz;
    exit_with(exit_code_reporting_errors([&] { return send_command(*a, c); }));
  });

  auto* server = ctl->add_subcommand("server", "The server itself");
  server->require_subcommand(1);
  auto* info = server->add_subcommand("info", "Map, uptime, session count, DDS vendor, version (HTTP)");
  info->add_flag("--json", a->json, "JSON object");
  info->callback([a, exit_with] { exit_with(exit_code_reporting_errors([&] { return cmd_server_info(*a); })); });
}

}  // namespace terraloc::cli
