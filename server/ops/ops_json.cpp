// Implementation of the operator API's JSON documents (nlohmann_json).
#include "ops/ops_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "track/terrain_tracker.hpp"

namespace terraloc::service {
namespace {

using nlohmann::json;

/// Vehicle ids come from the wire: bytes that are not UTF-8 become U+FFFD
/// instead of an exception that would fail the whole document.
std::string text(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

/// JSON has no NaN/Inf: they become null.
json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json session_object(const SessionInfo& s, const std::string& server_id) {
  json rej = json::object();
  for (std::size_t r = 0; r < s.counters.rejected.size(); ++r)
    rej[std::string(to_string(static_cast<RejectReason>(r)))] = s.counters.rejected[r];
  const bool placed = s.segment != kNoSegmentId;
  return json{{"vehicle_id", s.vehicle_id},
              {"server_id", server_id},
              {"sensor_profile", s.sensor_profile},
              {"status", std::string(to_string(static_cast<TrackStatus>(s.status)))},
              {"segment", placed ? json(s.segment) : json(nullptr)},
              {"s_m", placed ? number(s.s_m) : json(nullptr)},
              {"sigma_s_m", placed ? number(s.sigma_s_m) : json(nullptr)},
              {"v_mps", number(s.v_mps)},
              {"x_m", placed ? number(s.x_m) : json(nullptr)},
              {"y_m", placed ? number(s.y_m) : json(nullptr)},
              {"samples",
               {{"total", s.counters.samples},
                {"accepted", s.counters.accepted},
                {"gated", s.counters.gated},
                {"rejected", s.counters.rejected_total()},
                {"rejected_by_reason", rej},
                {"last_reject_reason",
                 s.last_reject_reason == 0
                     ? json(nullptr)
                     : json(std::string(to_string(static_cast<RejectReason>(s.last_reject_reason - 1))))},
                {"gaps_bridged", s.counters.gaps_bridged},
                {"gaps_reinitialized", s.counters.gaps_reinitialized}}},
              {"last_sample_t_s", number(s.last_sample_t_s)},
              {"estimate_latency_s", number(s.last_latency_s)},
              {"idle_s", number(s.idle_s)},
              {"estimate_rate_hz", number(s.estimate_rate_hz)}};
}

}  // namespace

std::string session_json(const SessionInfo& s, const std::string& server_id, bool with_trace) {
  json j = session_object(s, server_id);
  if (with_trace) {
    json t = json::array();
    for (const PitchTracePoint& p : s.trace)
      t.push_back({{"t_s", p.t_s}, {"measured_deg", number(p.measured_deg)}, {"map_deg", number(p.map_deg)}});
    j["pitch_trace"] = std::move(t);
  }
  return text(j);
}

std::string sessions_json(const std::vector<SessionInfo>& all, const std::string& server_id) {
  json a = json::array();
  for (const SessionInfo& s : all) a.push_back(session_object(s, server_id));
  return text(json{{"server_id", server_id}, {"count", all.size()}, {"sessions", std::move(a)}});
}

std::string map_json(const AttitudeMap& map) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  json segs = json::array();
  for (SegmentId id = 0; id < map.segment_count(); ++id) {
    const auto& seg = map.segment(id);
    // A two-way road is two segments over one polyline: draw it once.
    if (seg.reverse != kNoSegment && seg.reverse < id) continue;
    json pts = json::array();
    for (const Eigen::Vector2d& p : map.polyline(id)) {
      pts.push_back({std::round(p.x() * 10) / 10, std::round(p.y() * 10) / 10});
      x0 = std::min(x0, p.x());
      y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x());
      y1 = std::max(y1, p.y());
    }
    segs.push_back({{"id", id},
                    {"reverse", seg.reverse == kNoSegment ? json(nullptr) : json(seg.reverse)},
                    {"length_m", seg.length_m},
                    {"points", std::move(pts)}});
  }
  if (!std::isfinite(x0)) x0 = y0 = x1 = y1 = 0.0;
  return json{{"frame", "ENU"},
              {"segments", std::move(segs)},
              {"bounds", {{"x_min", x0}, {"y_min", y0}, {"x_max", x1}, {"y_max", y1}}}}
      .dump();
}

std::string server_info_json(const ServerInfo& i) {
  return json{{"server_id", i.server_id},       {"version", i.version},   {"dds_vendor", i.vendor},
              {"dds_domain", i.domain},         {"map", i.map},           {"map_segments", i.map_segments},
              {"map_length_m", i.map_length_m}, {"uptime_s", i.uptime_s}, {"sessions", i.sessions},
              {"ha", i.ha_enabled ? json{{"role", i.ha_role},
                                         {"priority", i.ha_priority},
                                         {"active", i.ha_active},
                                         {"takeovers", i.ha_takeovers}}
                                  : json{{"active", true}}},
              {"state_db", i.state_db},
              {"sessions_restored", i.sessions_restored},
              {"sessions_opened", i.sessions_opened}}
      .dump();
}

}  // namespace terraloc::service
