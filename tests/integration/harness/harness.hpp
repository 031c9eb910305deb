// The integration checks' shared harness: start and stop a terraloc-server
// (or any program) as a child that never outlives the check, bounded waits,
// the operator endpoint's JSON, and the comparison of served answers with
// the offline tracker's.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <csignal>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "map/attitude_map.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc::harness {

using Clock = std::chrono::steady_clock;

/// Seconds from a to b.
inline double secs(Clock::time_point a, Clock::time_point b = Clock::now()) {
  return std::chrono::duration<double>(b - a).count();
}

/// Served and offline numbers agree: equal, or within 1e-9 relative (the
/// same code on the same input; only a different compiler path may differ).
bool close_enough(double a, double b);

/// Starts args[0] with args, stdout and stderr to `log`. The child gets
/// `death_signal` when the check dies (a server left behind would answer the
/// next run on the same domain).
pid_t spawn(const std::vector<std::string>& args, const std::string& log, int death_signal = SIGKILL);

/// Waits for the child at most timeout_s: its exit status (128 + signal when
/// killed), or -1 after killing it when it did not exit in time.
int reap(pid_t pid, double timeout_s);

/// Polls `done` every `poll_ms` until it holds (true) or timeout_s passes (false).
bool wait_until(double timeout_s, const std::function<bool()>& done, int poll_ms = 50);

/// What the server's tracker must answer: an offline TerrainTracker with the
/// options the server derives for `sensor` at `rate_hz`, started from the
/// session's known start, stepped through `readings` (one answer each).
struct OfflineAnswer {
  SampleVerdict verdict = SampleVerdict::kAccepted;
  TrackEstimate estimate;
};
std::vector<OfflineAnswer> offline_answers(const AttitudeMap& map, const SensorProfile& sensor, double rate_hz,
                                           const client::SessionSpec& spec,
                                           const std::vector<client::AttitudeReading>& readings);

/// GET http://127.0.0.1:port<path> as JSON; nullopt when unreachable, not 200 or not JSON.
std::optional<nlohmann::json> get_json(int port, const char* path);

/// GET http://127.0.0.1:port<path>'s body; nullopt when unreachable or not 200.
std::optional<std::string> get_text(int port, const char* path);

/// /readyz answers 200 within timeout_s.
bool wait_ready(int port, double timeout_s);

}  // namespace terraloc::harness
