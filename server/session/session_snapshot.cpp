// Binary encoding of SessionSnapshot: one frame "TLSS" (core/byte_codec.hpp).
#include "session/session_snapshot.hpp"

#include "core/byte_codec.hpp"

namespace terraloc::service {
namespace {

constexpr char kMagic[5] = "TLSS";
constexpr std::size_t kMaxTrackerBytes = 16u << 20;

}  // namespace

std::vector<std::uint8_t> encode_session_snapshot(const SessionSnapshot& s) {
  const std::vector<std::uint8_t> tracker = encode_tracker_snapshot(s.tracker);
  ByteWriter w;
  w.buffer().reserve(tracker.size() + 512);
  begin_frame(w, kMagic, kSessionSnapshotVersion);
  const ControlMsg& o = s.open;
  w.str(o.vehicle_id);
  w.str(o.sensor_profile);
  w.f64(o.gyro_n);
  w.f64(o.gyro_b);
  w.f64(o.gyro_tc);
  w.u8(o.attitude_mode);
  w.f64(o.rate_hz);
  w.f64(o.t0_s);
  w.u64(o.seed);
  w.boolean(o.hint.has_value());
  const PositionHint h = o.hint.value_or(PositionHint{});
  w.u32(h.segment);
  for (double v : {h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps}) w.f64(v);
  w.u32(static_cast<std::uint32_t>(o.route.size()));
  for (std::uint32_t seg : o.route) w.u32(seg);
  w.u64(s.counters.samples);
  w.u64(s.counters.accepted);
  w.u64(s.counters.gated);
  w.u32(static_cast<std::uint32_t>(s.counters.rejected.size()));
  for (std::size_t v : s.counters.rejected) w.u64(v);
  w.boolean(s.has_seq);
  w.u64(s.last_seq);
  w.f64(s.last_sample_t_s);
  w.f64(s.estimate_rate_hz);
  w.f64(s.last_published_t_s);
  w.bytes(tracker);
  end_frame(w);
  return std::move(w.buffer());
}

Result<SessionSnapshot> decode_session_snapshot(const std::uint8_t* data, std::size_t size) {
  auto frame =
      open_frame(data, size, kMagic, kSessionSnapshotVersion, kSessionSnapshotVersion, "session snapshot");
  if (!frame) return Error{frame.error()};
  ByteReader r(frame->data, frame->size);
  SessionSnapshot s;
  ControlMsg& o = s.open;
  o.kind = ControlKind::kOpen;
  o.vehicle_id = r.str("vehicle id", kMaxVehicleIdLength);
  o.sensor_profile = r.str("sensor profile", kMaxProfileNameLength);
  o.gyro_n = r.f64("gyro_n");
  o.gyro_b = r.f64("gyro_b");
  o.gyro_tc = r.f64("gyro_tc");
  o.attitude_mode = r.u8("attitude_mode");
  o.rate_hz = r.f64("rate_hz");
  o.t0_s = r.f64("t0_s");
  o.seed = r.u64("seed");
  const bool has_hint = r.boolean("hint flag");
  PositionHint h;
  h.segment = r.u32("hint segment");
  for (double* v : {&h.s_m, &h.sigma_s_m, &h.v_mps, &h.sigma_v_mps}) *v = r.f64("hint");
  if (has_hint) o.hint = h;
  o.route.resize(r.count("route hint length", kMaxRouteHint, 4));
  for (std::uint32_t& seg : o.route) seg = r.u32("route hint");
  s.counters.samples = r.u64("counters");
  s.counters.accepted = r.u64("counters");
  s.counters.gated = r.u64("counters");
  const std::size_t reasons = r.count("reject reason count", 64, 8);
  for (std::size_t i = 0; i < reasons; ++i) {
    const std::uint64_t v = r.u64("reject counters");
    if (i < s.counters.rejected.size()) s.counters.rejected[i] = v;  // newer reasons: dropped
  }
  s.has_seq = r.boolean("sequence flag");
  s.last_seq = r.u64("last sequence");
  s.last_sample_t_s = r.f64("last sample time");
  s.estimate_rate_hz = r.f64("estimate rate");
  s.last_published_t_s = r.f64("last published time");
  const std::vector<std::uint8_t> tracker = r.bytes("tracker snapshot", kMaxTrackerBytes);
  if (!r.ok()) return Error{"session snapshot: " + r.error()};
  if (r.remaining() != 0)
    return Error{"session snapshot: " + std::to_string(r.remaining()) + " unread bytes after the last field"};
  if (o.vehicle_id.empty()) return Error{"session snapshot: empty vehicle id"};
  auto t = decode_tracker_snapshot(tracker.data(), tracker.size());
  if (!t) return Error{"session snapshot of '" + o.vehicle_id + "': " + t.error()};
  s.tracker = std::move(t).value();
  return s;
}

}  // namespace terraloc::service
