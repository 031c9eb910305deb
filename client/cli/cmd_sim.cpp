// `terraloc sim`: a simulated fleet against a running terraloc-server — every
// vehicle publishes noisy attitude through the client library in real time,
// collects its estimates and is scored against its true drive.
#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "cli/fleet_sim.hpp"
#include "cli/map_source.hpp"
#include "cli/security_options.hpp"
#include "cli/sensor_options.hpp"
#include "map/map_regions.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct SimArgs {
  std::string map = "builtin";
  std::size_t vehicles = 4;
  std::string sensors = "HG1700";
  double duration_s = 60.0;
  double rate_hz = 100.0;
  std::string dds = "cyclone";
  std::uint32_t domain = 0;
  std::uint64_t seed = 1;
  std::string id_prefix = "sim-vehicle-";
  bool unknown_start = false;
  bool json = false;
  double connect_timeout_s = 15.0;
  SecurityArgs security;
  std::uint32_t regions = 0;
  bool batch = false;
};

/// What the receive callback stores for one vehicle.
struct Inbox {
  std::mutex mu;
  std::vector<client::PositionFix> fixes;
  std::vector<Clock::time_point> arrived;  ///< receipt time of each fix
};

const char* status_name(std::uint8_t s) {
  switch (s) {
    case 0:
      return "init";
    case 1:
      return "tracking";
    case 2:
      return "uncertain";
    case 3:
      return "lost";
  }
  return "?";
}

void live_table(const AttitudeMap& map, const std::vector<SimVehicle>& fleet,
                std::vector<std::unique_ptr<Inbox>>& in,
                const std::vector<std::unique_ptr<client::VehicleClient>>& clients, double t) {
  std::string out =
      fmt::format("\033[H\033[Jterraloc sim — t = {:.0f} s\n{:<18} {:<11} {:>7} {:>7} {:>9} {:>8} {:<9}\n", t,
                  "vehicle", "sensor", "sent", "answers", "|error| m", "sigma m", "status");
  const std::size_t shown = std::min<std::size_t>(fleet.size(), 24);
  for (std::size_t i = 0; i < shown; ++i) {
    client::PositionFix last;
    std::size_t n = 0;
    {
      std::lock_guard l(in[i]->mu);
      n = in[i]->fixes.size();
      if (n) last = in[i]->fixes.back();
    }
    std::string err = "-";
    if (n && last.segment < map.segment_count() && last.seq < fleet[i].drive.samples.size()) {
      bool wrong = false;
      err = fmt::format("{:.2f}", std::abs(along_road_error(map, fleet[i].drive, last.seq, last.segment,
                                                            last.s_m, &wrong)));
    }
    out += fmt::format("{:<18} {:<11} {:>7} {:>7} {:>9} {:>8.2f} {:<9}\n", fleet[i].id, fleet[i].sensor,
                       clients[i]->published(), n, err, last.sigma_s_m, n ? status_name(last.status) : "-");
  }
  if (shown < fleet.size()) out += fmt::format("... and {} more\n", fleet.size() - shown);
  std::fputs(out.c_str(), stdout);
  std::fflush(stdout);
}

void run_sim(const SimArgs& a) {
  const AttitudeMap map = resolve_map(a.map);
  FleetOptions fo;
  fo.vehicles = a.vehicles;
  fo.sensors = split_list(a.sensors);
  fo.duration_s = a.duration_s;
  fo.rate_hz = a.rate_hz;
  fo.seed = a.seed;
  fo.unknown_start = a.unknown_start;
  fo.id_prefix = a.id_prefix;
  if (a.id_prefix.empty() || a.id_prefix.size() + std::to_string(a.vehicles).size() > 32)
    fail("--id-prefix must be 1.." + std::to_string(32 - std::to_string(a.vehicles).size()) +
         " characters (vehicle ids are at most 32)");
  const std::vector<SimVehicle> fleet = make_fleet(map, SensorCatalog::builtin(), fo);

  client::ConnectionOptions co{a.dds, a.domain,
                               std::chrono::milliseconds(static_cast<long>(a.connect_timeout_s * 1000))};
  co.security = security_files(a.security);
  co.regions = a.regions;
  co.batch = a.batch;
  std::optional<MapRegions> regions;
  if (a.regions > 0) {
    auto r = MapRegions::split(map, a.regions);
    if (!r) fail(r.error());
    regions = std::move(r).value();
  }
  auto created = client::Connection::create(co);
  if (!created) fail(created.error());
  std::unique_ptr<client::Connection> conn = std::move(created).value();
  std::vector<std::unique_ptr<Inbox>> inbox;
  std::vector<std::unique_ptr<client::VehicleClient>> clients;
  for (const SimVehicle& v : fleet) {
    inbox.push_back(std::make_unique<Inbox>());
    auto c = std::make_unique<client::VehicleClient>(*conn, v.id);
    Inbox* box = inbox.back().get();
    c->on_fix([box](const client::PositionFix& f) {
      std::lock_guard l(box->mu);
      box->fixes.push_back(f);
      box->arrived.push_back(Clock::now());
    });
    if (const Status st = c->open(v.spec, std::chrono::seconds(10)); !st)
      fail("open " + v.id + ": " + st.error());
    clients.push_back(std::move(c));
  }

  const bool tty = !a.json && isatty(STDOUT_FILENO) != 0;
  const auto t0 = Clock::now();
  auto next_table = t0;
  std::size_t n_samples = 0;
  for (const auto& v : fleet) n_samples = std::max(n_samples, v.readings.size());
  std::size_t publish_failures = 0;
  for (std::size_t k = 0; k < n_samples; ++k) {
    for (std::size_t i = 0; i < fleet.size(); ++i)
      if (k < fleet[i].readings.size() && !clients[i]->publish(fleet[i].readings[k])) publish_failures++;
    conn->flush();
    const auto now = Clock::now();
    if (tty && now >= next_table) {
      live_table(map, fleet, inbox, clients, std::chrono::duration<double>(now - t0).count());
      next_table = now + std::chrono::seconds(1);
    }
    std::this_thread::sleep_until(t0 + std::chrono::duration<double>(static_cast<double>(k + 1) / a.rate_hz));
  }
  const auto deadline = Clock::now() + std::chrono::seconds(15);
  for (std::size_t i = 0; i < clients.size(); ++i) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    clients[i]->wait_for_fixes(fleet[i].readings.size(), std::max(left, std::chrono::milliseconds(0)));
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::vector<std::vector<client::HandOverEvent>> handovers;
  for (auto& c : clients) handovers.push_back(c->handovers());
  for (auto& c : clients) c->close();

  std::vector<VehicleScore> scores;
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    std::vector<client::PositionFix> fixes;
    {
      std::lock_guard l(inbox[i]->mu);
      fixes = inbox[i]->fixes;
    }
    scores.push_back(score_vehicle(map, fleet[i], fixes, clients[i]->published()));
  }
  std::vector<std::size_t> clients_published, clients_dropped;
  for (auto& c : clients) {
    clients_published.push_back(c->published());
    clients_dropped.push_back(c->duplicates_dropped());
  }
  clients.clear();

  // Per-sensor aggregation (sample-weighted).
  struct Agg {
    std::size_t vehicles = 0, published = 0, answered = 0, scored = 0, tracking = 0;
    double sum_abs = 0, sum2 = 0, max_abs = 0;
  };
  std::map<std::string, Agg> per_sensor;
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    Agg& g = per_sensor[fleet[i].sensor];
    const VehicleScore& s = scores[i];
    g.vehicles++;
    g.published += s.published;
    g.answered += s.answered;
    g.scored += s.scored;
    g.tracking += s.tracking;
    g.sum_abs += s.mean_abs_m * static_cast<double>(s.scored);
    g.sum2 += s.rms_m * s.rms_m * static_cast<double>(s.scored);
    g.max_abs = std::max(g.max_abs, s.max_abs_m);
  }

  if (a.json) {
    nlohmann::json j = {{"dds", a.dds},         {"domain", a.domain}, {"duration_s", a.duration_s},
                        {"rate_hz", a.rate_hz}, {"wall_s", wall_s},   {"publish_failures", publish_failures}};
    for (std::size_t i = 0; i < fleet.size(); ++i) {
      const VehicleScore& s = scores[i];
      j["vehicles"].push_back(
          {{"id", fleet[i].id},
           {"sensor", fleet[i].sensor},
           {"published", s.published},
           {"answered", s.answered},
           {"mean_abs_error_m", s.mean_abs_m},
           {"rms_error_m", s.rms_m},
           {"max_abs_error_m", s.max_abs_m},
           {"final_abs_error_m", s.final_abs_m},
           {"tracking_fraction", s.scored ? double(s.tracking) / double(s.scored) : 0.0}});
      nlohmann::json& jv = j["vehicles"].back();
      // Exactly-once accounting by seq, and the longest wait between two estimates.
      std::vector<std::uint32_t> times(clients_published[i], 0);
      double max_gap = 0;
      {
        std::lock_guard l(inbox[i]->mu);
        for (const auto& f : inbox[i]->fixes)
          if (f.seq < times.size()) times[f.seq]++;
        for (std::size_t k = 1; k < inbox[i]->arrived.size(); ++k)
          max_gap = std::max(max_gap,
                             std::chrono::duration<double>(inbox[i]->arrived[k] - inbox[i]->arrived[k - 1]).count());
      }
      std::size_t missing = 0, duplicates = 0, missing_after_first = 0;
      std::size_t first = times.size();
      for (std::size_t k = 0; k < times.size(); ++k) {
        const std::uint32_t n = times[k];
        if (n > 0 && first == times.size()) first = k;
        missing += n == 0;
        missing_after_first += n == 0 && first < k;
        duplicates += n > 1 ? n - 1 : 0;
      }
      // Received on the wire: the ones the client library dropped as already
      // delivered count too (two servers answering the same vehicle).
      duplicates += clients_dropped[i];
      jv["missing"] = missing;
      // Samples after the first one answered that were never answered (a
      // fleet streaming before its servers are up: what counts once served).
      jv["first_answered_seq"] = first < times.size() ? nlohmann::json(first) : nlohmann::json(nullptr);
      jv["missing_after_first_answer"] = missing_after_first;
      jv["duplicates"] = duplicates;
      jv["max_gap_s"] = max_gap;
      if (regions) {
        std::size_t crossings = 0;
        const auto& truth = fleet[i].drive.samples;
        for (std::size_t k = 1; k < truth.size(); ++k)
          crossings += regions->region_of(truth[k].segment) != regions->region_of(truth[k - 1].segment);
        jv["true_region_changes"] = crossings;
        jv["handovers"] = nlohmann::json::array();
        for (const client::HandOverEvent& h : handovers[i]) {
          const bool on_map = h.segment < map.segment_count();
          // Hand-over notice -> first answer from the new server (seq after the last old one).
          double to_answer = -1, err_after = 0;
          {
            std::lock_guard l(inbox[i]->mu);
            // Largest along-road error over the 5 s after the hand-over.
            for (const auto& f : inbox[i]->fixes) {
              if (f.seq <= h.seq || f.seq > h.seq + static_cast<std::uint64_t>(5 * a.rate_hz) ||
                  f.seq >= fleet[i].drive.samples.size() || f.segment >= map.segment_count())
                continue;
              bool wrong = false;
              const double e = along_road_error(map, fleet[i].drive, f.seq, f.segment, f.s_m, &wrong);
              if (std::isfinite(e)) err_after = std::max(err_after, std::abs(e));
            }
            for (std::size_t k = 0; k < inbox[i]->fixes.size(); ++k)
              if (inbox[i]->fixes[k].seq == h.seq + 1) {
                to_answer = std::chrono::duration<double>(inbox[i]->arrived[k] - h.received).count();
                break;
              }
          }
          jv["handovers"].push_back({{"seq", h.seq},
                                     {"to_region", h.to_region},
                                     {"segment", h.segment},
                                     {"s_m", h.s_m},
                                     {"notice_to_next_answer_s", to_answer},
                                     {"max_abs_error_next_5s_m", err_after},
                                     {"segment_region", on_map ? regions->region_of(h.segment) : kNoRegion},
                                     {"segment_starts_at_border", on_map && regions->starts_at_border(h.segment)}});
        }
      }
    }
    for (const auto& [name, g] : per_sensor)
      j["sensors"].push_back({{"sensor", name},
                              {"vehicles", g.vehicles},
                              {"published", g.published},
                              {"answered", g.answered},
                              {"mean_abs_error_m", g.scored ? g.sum_abs / double(g.scored) : 0.0},
                              {"rms_error_m", g.scored ? std::sqrt(g.sum2 / double(g.scored)) : 0.0},
                              {"max_abs_error_m", g.max_abs}});
    std::puts(j.dump(2).c_str());
    return;
  }
  if (tty) std::fputs("\033[H\033[J", stdout);
  fmt::print(
      "terraloc sim: {} vehicles, {:.0f} s at {:.0f} Hz over {} domain {} (wall {:.1f} s, {} publish "
      "failures)\n",
      fleet.size(), a.duration_s, a.rate_hz, a.dds, a.domain, wall_s, publish_failures);
  fmt::print("{:<18} {:<11} {:>7} {:>7} {:>9} {:>8} {:>8} {:>9} {:>7}\n", "vehicle", "sensor", "sent",
             "answers", "mean|e|", "rms", "max|e|", "final|e|", "track%");
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    const VehicleScore& s = scores[i];
    fmt::print("{:<18} {:<11} {:>7} {:>7} {:>9.2f} {:>8.2f} {:>8.2f} {:>9.2f} {:>7.1f}\n", fleet[i].id,
               fleet[i].sensor, s.published, s.answered, s.mean_abs_m, s.rms_m, s.max_abs_m, s.final_abs_m,
               s.scored ? 100.0 * double(s.tracking) / double(s.scored) : 0.0);
  }
  fmt::print("\nper sensor:\n{:<11} {:>8} {:>9} {:>9} {:>9} {:>8} {:>8} {:>7}\n", "sensor", "vehicles",
             "sent", "answers", "mean|e|", "rms", "max|e|", "track%");
  for (const auto& [name, g] : per_sensor)
    fmt::print("{:<11} {:>8} {:>9} {:>9} {:>9.2f} {:>8.2f} {:>8.2f} {:>7.1f}\n", name, g.vehicles,
               g.published, g.answered, g.scored ? g.sum_abs / double(g.scored) : 0.0,
               g.scored ? std::sqrt(g.sum2 / double(g.scored)) : 0.0, g.max_abs,
               g.scored ? 100.0 * double(g.tracking) / double(g.scored) : 0.0);
}

}  // namespace

void register_sim(CLI::App& app) {
  auto a = std::make_shared<SimArgs>();
  auto* c = app.add_subcommand(
      "sim", "Simulated fleet against a running terraloc-server (DDS), scored against truth");
  c->add_option("--map", a->map, "Terrain map database, or 'builtin' (must match the server's)")
      ->capture_default_str();
  c->add_option("--vehicles", a->vehicles, "Number of vehicles")
      ->capture_default_str()
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000}));
  c->add_option("--sensor", a->sensors, "Sensor profile(s), comma-separated, assigned round-robin")
      ->capture_default_str();
  c->add_option("--duration", a->duration_s, "Drive length [s]")->capture_default_str()->check(finite_positive(1e7));
  c->add_option("--rate", a->rate_hz, "IMU sample rate [Hz]")->capture_default_str()->check(finite_positive(1e4));
  c->add_option("--dds", a->dds, "DDS implementation: cyclone|fastdds")->capture_default_str();
  c->add_option("--domain", a->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0u, 232u));
  add_security_options(c, a->security, "vehicle");
  c->add_option("--seed", a->seed, "Random seed")->capture_default_str();
  c->add_option("--id-prefix", a->id_prefix, "Vehicle ids: PREFIX0, PREFIX1, ...")->capture_default_str();
  c->add_option("--connect-timeout", a->connect_timeout_s, "Wait this long for the server [s]")
      ->capture_default_str()
      ->check(finite_positive(86400.0));
  c->add_flag("--unknown-start", a->unknown_start, "No start hint: the server searches the whole map");
  c->add_option("--regions", a->regions,
                "Sharded servers: their region count (0: unsharded); the JSON report adds hand-overs")
      ->capture_default_str()
      ->check(CLI::Range(0u, 1024u));
  c->add_flag("--batch", a->batch,
              "Fleet batches: every vehicle's sample of one period in one AttitudeBatch, answers as EstimateBatch "
              "(the servers need --batch / dds.batch: true)");
  c->add_flag("--json", a->json, "JSON report on stdout (no live table)");
  c->callback([a] { run_sim(*a); });
}

}  // namespace terraloc::cli
