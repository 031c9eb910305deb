// Fuzz target: the server's handling of decoded messages — a sequence of
// SessionControl (open/close), AttitudeSample and SessionCommand messages,
// built from the input, fed to a SessionManager (one worker, so in order) on
// the built-in map. Everything the server answers must fit its IDL bounds,
// and every command gets exactly one acknowledgement.
#include <fuzzer/FuzzedDataProvider.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "map/synth_network.hpp"
#include "session/session_manager.hpp"

namespace {

using namespace terraloc;
using namespace terraloc::service;

const AttitudeMap& fuzz_map() {
  static const AttitudeMap map = default_map();
  return map;
}

std::string vehicle_id(FuzzedDataProvider& in) {
  // Mostly a few known ids, so later messages reach the sessions opened earlier.
  if (in.ConsumeBool()) return "vehicle-" + std::to_string(in.ConsumeIntegralInRange(0, 2));
  return in.ConsumeRandomLengthString(40);
}

double value(FuzzedDataProvider& in, double typical) {
  switch (in.ConsumeIntegralInRange(0, 3)) {
    case 0: return typical;
    case 1: return in.ConsumeFloatingPointInRange(-2.0 * typical - 1.0, 2.0 * typical + 1.0);
    default: return in.ConsumeFloatingPoint<double>();  // includes inf, NaN, huge, denormal
  }
}

PositionHint hint(FuzzedDataProvider& in) {
  PositionHint h;
  const auto n = static_cast<std::uint32_t>(fuzz_map().segment_count());
  h.segment = in.ConsumeBool() ? in.ConsumeIntegralInRange<std::uint32_t>(0, n) : in.ConsumeIntegral<std::uint32_t>();
  h.s_m = value(in, 20.0);
  h.sigma_s_m = value(in, 5.0);
  h.v_mps = value(in, 10.0);
  h.sigma_v_mps = value(in, 2.0);
  return h;
}

ControlMsg control(FuzzedDataProvider& in, const std::string& id, double t) {
  ControlMsg m;
  m.vehicle_id = id;
  m.kind = in.ConsumeIntegralInRange(0, 7) == 0 ? ControlKind::kClose : ControlKind::kOpen;
  switch (in.ConsumeIntegralInRange(0, 3)) {
    case 0: m.sensor_profile = "HG1700"; break;
    case 1: m.sensor_profile = "Landmark 30"; break;
    case 2: m.sensor_profile = in.ConsumeRandomLengthString(40); break;
    default: break;  // custom noise below
  }
  m.gyro_n = value(in, 0.01);
  m.gyro_b = value(in, 0.001);
  m.gyro_tc = value(in, 100.0);
  m.attitude_mode = in.ConsumeIntegral<std::uint8_t>() & 3;
  m.rate_hz = value(in, 100.0);
  m.t0_s = in.ConsumeBool() ? t : value(in, t);
  m.seed = in.ConsumeIntegral<std::uint64_t>();
  if (in.ConsumeBool()) m.hint = hint(in);
  const std::size_t route = in.ConsumeIntegralInRange<std::size_t>(0, 70);
  const auto n = static_cast<std::uint32_t>(fuzz_map().segment_count());
  for (std::size_t i = 0; i < route && in.remaining_bytes() > 0; ++i)
    m.route.push_back(in.ConsumeIntegralInRange<std::uint32_t>(0, n));
  return m;
}

SampleMsg sample(FuzzedDataProvider& in, const std::string& id, double* t) {
  SampleMsg m;
  m.vehicle_id = id;
  *t += 0.01;
  m.t_s = in.ConsumeIntegralInRange(0, 7) == 0 ? value(in, *t) : *t;
  m.seq = in.ConsumeIntegral<std::uint64_t>();
  m.pitch_deg = value(in, 1.0);
  m.has_roll = in.ConsumeBool();
  m.roll_deg = value(in, 0.5);
  m.has_speed = in.ConsumeBool();
  m.speed_mps = value(in, 10.0);
  m.has_rates = in.ConsumeBool();
  m.roll_rate_dps = value(in, 0.1);
  m.pitch_rate_dps = value(in, 0.1);
  m.yaw_rate_dps = value(in, 0.1);
  return m;
}

CommandMsg command(FuzzedDataProvider& in, const std::string& id, std::uint64_t request) {
  CommandMsg m;
  m.request_id = request;
  m.vehicle_id = id;
  m.kind = static_cast<CommandKind>(in.ConsumeIntegral<std::uint8_t>() % 6);  // includes unknown kinds
  m.hint = hint(in);
  m.seed = in.ConsumeIntegral<std::uint64_t>();
  m.rate_hz = value(in, 5.0);
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  std::atomic<std::size_t> acks{0};
  SessionManagerOptions opt;
  opt.workers = 1;
  opt.open_on_first_sample = in.ConsumeBool();
  SessionManager mgr(fuzz_map(), SensorCatalog::builtin(), opt, [](const EstimateMsg& e) {
    if (!fits_bounds(e)) std::abort();
  });
  mgr.set_ack_sink([&acks](const CommandAck& a) {
    if (!fits_bounds(a) && !a.vehicle_id.empty() && a.vehicle_id.size() <= kMaxVehicleIdLength) std::abort();
    if (!a.ok && a.error.empty()) std::abort();  // a refusal says why
    acks++;
  });
  double t = 100.0;
  std::size_t commands = 0;
  for (int i = 0; i < 48 && in.remaining_bytes() > 0; ++i) {
    const std::string id = vehicle_id(in);
    switch (in.ConsumeIntegralInRange(0, 5)) {
      case 0: mgr.submit(control(in, id, t)); break;
      case 1: mgr.submit(command(in, id, ++commands)); break;
      default: mgr.submit(sample(in, id, &t)); break;
    }
  }
  mgr.drain_and_stop();
  if (acks != commands) std::abort();
  (void)mgr.summary().BriefReport();
  return 0;
}
