// `terraloc replay FILE.csv`: streams a recorded attitude log of one vehicle
// to a running terraloc-server and prints the estimates it gets back as CSV.
// Log columns (header row, any order): t_s, pitch_deg required; roll_deg,
// yaw_deg, speed_mps, a quality column optional (docs/FORMATS.md).
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <thread>

#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "io/quality_guard.hpp"
#include "cli/security_options.hpp"
#include "cli/sensor_options.hpp"
#include "io/attitude_log.hpp"
#include "terraloc/vehicle_client.hpp"

namespace terraloc::cli {
namespace {

struct ReplayArgs {
  std::string file, vehicle = "replay-vehicle", sensor = "HG1700", dds = "cyclone", start, quality_column;
  bool quality_keeps_speed = true, odometer = true, roll = true;
  double quality_guard_s = io::kDefaultQualityGuardS;
  std::uint32_t domain = 0;
  double speedup = 1.0;
  double rate_hz = 100.0;
  bool strapdown = false;
  SecurityArgs security;
};

std::vector<client::AttitudeReading> read_log(const std::string& path, const std::string& quality_column,
                                              double quality_guard_s, bool keep_failed_speed, bool odometer,
                                              bool roll) {
  io::AttitudeLogOptions lo;
  lo.quality_column = quality_column;
  lo.quality_guard_s = quality_guard_s;
  lo.keep_failed_speed = keep_failed_speed && odometer;
  auto log = io::read_attitude_log(path, lo);
  if (!log) fail(log.error());
  std::vector<client::AttitudeReading> out;
  out.reserve(log->rows.size());
  for (io::AttitudeLogRow r : log->rows) {
    if (!odometer) r.speed_mps = NAN;
    if (!roll) r.roll_deg = NAN;
    client::AttitudeReading a;
    a.t_s = r.t_s;
    a.pitch_deg = r.pitch_deg;
    a.roll_deg = r.roll_deg;
    a.yaw_deg = r.yaw_deg;
    a.speed_mps = r.speed_mps;
    out.push_back(a);
  }
  return out;
}

void run_replay(const ReplayArgs& a) {
  const auto log = read_log(a.file, a.quality_column, a.quality_guard_s, a.quality_keeps_speed, a.odometer, a.roll);
  client::SessionSpec spec;
  spec.sensor_profile = a.sensor;
  spec.strapdown = a.strapdown;
  spec.rate_hz = a.rate_hz;
  // A rate the server refuses (bad_rate) must not turn t0 into ±inf first.
  spec.t0_s = log.front().t_s - (a.rate_hz > 0 && std::isfinite(a.rate_hz) ? 1.0 / a.rate_hz : 0.0);
  if (!a.start.empty()) {
    const Result<StartFlag> parsed = parse_start_flag(a.start);
    if (!parsed) fail(parsed.error());
    const StartFlag& st = *parsed;
    client::StartHint h;
    h.segment = st.segment;
    h.s_m = st.s_m;
    h.v_mps = st.v_mps;
    spec.start = h;
  }
  client::ConnectionOptions co{a.dds, a.domain, std::chrono::seconds(15)};
  co.security = security_files(a.security);
  auto created = client::Connection::create(co);
  if (!created) fail(created.error());
  const std::unique_ptr<client::Connection> conn = std::move(created).value();
  client::VehicleClient vc(*conn, a.vehicle);
  if (const Status st = vc.open(spec, std::chrono::seconds(10)); !st) fail("open: " + st.error());
  std::puts("t_s,seq,verdict,segment,s_m,sigma_s_m,v_mps,x_m,y_m,lat_deg,lon_deg,status,nis,reason");
  auto print = [](const std::vector<client::PositionFix>& fixes) {
    for (const auto& f : fixes)
      std::printf("%.3f,%llu,%u,%u,%.3f,%.3f,%.3f,%.2f,%.2f,%.7f,%.7f,%u,%.3f,%s\n", f.t_s,
                  static_cast<unsigned long long>(f.seq), f.verdict, f.segment, f.s_m, f.sigma_s_m, f.v_mps,
                  f.x_m, f.y_m, f.lat_deg, f.lon_deg, f.status, f.nis,
                  client::reject_reason_name(f.reason).c_str());
  };
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& r : log) {
    if (a.speedup > 0)
      std::this_thread::sleep_until(t0 +
                                    std::chrono::duration<double>((r.t_s - log.front().t_s) / a.speedup));
    if (!vc.publish(r)) fail("publish failed");
    print(vc.poll());
  }
  vc.wait_for_fixes(log.size(), std::chrono::seconds(15));
  print(vc.poll());
  vc.close();
  std::fprintf(stderr, "replay: %zu samples sent, %zu estimates received\n", log.size(), vc.fixes_received());
}

}  // namespace

void register_replay(CLI::App& app) {
  auto a = std::make_shared<ReplayArgs>();
  auto* c =
      app.add_subcommand("replay", "Stream a recorded attitude log (CSV) of one vehicle to terraloc-server");
  c->add_option("file", a->file, "CSV log: t_s,pitch_deg[,roll_deg][,yaw_deg][,speed_mps]")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--vehicle", a->vehicle, "Vehicle id (1..32 bytes, no control characters)")->capture_default_str();
  c->add_option("--sensor", a->sensor, "Sensor profile name")->capture_default_str();
  c->add_flag("--strapdown", a->strapdown, "Attitude from the strapdown model (default direct)");
  c->add_option("--rate", a->rate_hz, "Nominal sample rate [Hz]")
      ->capture_default_str()
      ->check(finite_positive(1e4));
  c->add_option("--start", a->start, "Known start SEGMENT,S_M[,V_MPS] (default: unknown start)");
  c->add_option("--col-quality", a->quality_column,
                "Send attitude only from rows where this column is 1 (e.g. rtk_fixed); see --quality-drops-rows");
  c->add_option("--quality-guard", a->quality_guard_s, "With --col-quality: a row passing it within this many seconds of a failing one is treated as failing too (an RTK receiver flags a lost fix only after its attitude has degraded; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  c->add_flag("--quality-keeps-speed,!--quality-drops-rows", a->quality_keeps_speed,
              "With --col-quality: a failing row still sends its speed_mps as an odometer-only sample (NaN pitch; "
              "default), or is not sent");
  c->add_flag("--odometer,!--no-odometer", a->odometer, "Send the log's speed_mps (default on)");
  c->add_flag("--roll,!--no-roll", a->roll, "Send the log's roll_deg (default on)");
  c->add_option("--speedup", a->speedup,
                "Replay speed factor (0: as fast as possible; the server rejects samples beyond "
                "input.rate_limit_factor, 4 by default, x the declared --rate)")
      ->capture_default_str()
      ->check(finite_in(0.0, 1e6));
  c->add_option("--dds", a->dds, "DDS implementation: cyclone|fastdds")->capture_default_str();
  c->add_option("--domain", a->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0u, 232u));
  add_security_options(c, a->security, "vehicle");
  c->callback([a] { run_replay(*a); });
}

}  // namespace terraloc::cli
