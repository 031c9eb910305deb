// The complete resumable state of a TerrainTracker as plain data, and its
// versioned binary encoding (layout in docs/FORMATS.md, "Tracker snapshot"):
// what a checkpoint stores and what a session hand-over will carry.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "track/standstill_detector.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

/// Format version written by encode_tracker_snapshot(); decoding also reads
/// versions 2 to 4 (no window match / no guard / no guard calm count: off).
inline constexpr std::uint16_t kTrackerSnapshotVersion = 7;
/// Branch decisions kept in a snapshot (the newest): history, not state.
inline constexpr std::size_t kSnapshotDecisions = 64;

/// One UKF hypothesis: state [s, v, b, a, k], covariance, its segment chain,
/// weight (versions before 7 had no k: it is restored as 0 with its prior).
struct HypothesisSnapshot {
  std::array<double, 5> x{};
  std::array<double, 25> P{};  ///< row-major
  std::vector<SegmentId> path_segments;
  std::vector<double> path_starts;  ///< path distance of each segment's start
  std::uint32_t path_current = 0;   ///< index of the current segment in the chain
  double logw = 0.0;
  std::uint64_t route_pos = 0;
  double branched_at = NAN;
  NodeId branch_node = 0;
  std::uint64_t branch_candidates = 0;
  bool judged_from_junction = false;
  double odo = 0.0;  ///< path origin shifts so far (version 3)
};

/// What the particle filter was doing. Its particles are not stored (5,000 to
/// 100,000 of them): on restore the search starts again with the same seed.
enum class SearchPhase : std::uint8_t {
  kNone = 0,        ///< tracking with the UKF bank: resumes exactly
  kInitial = 1,     ///< unknown start: a new network-wide search
  kRelocating = 2,  ///< after a loss: a new local search around the best hypothesis
};

struct TrackerSnapshot {
  TrackerOptions options;
  std::vector<SegmentId> route;
  std::vector<HypothesisSnapshot> hypotheses;
  SearchPhase search = SearchPhase::kNone;
  std::uint64_t seed = 1;
  double t_s = NAN, dt_s = 0.01, converged_at_s = NAN, scale_m = 0.0;
  double last_nis = 0.0, nis_ema = 1.0;
  std::uint64_t updates_since_start = 0, recent_updates = 0, recent_gated = 0;
  TrackerCounters counters;
  std::vector<BranchDecision> decisions;  ///< at most kSnapshotDecisions, oldest first
  bool standstill_ready = false;
  StandstillDetector::State standstill;
  bool pulling_away = false;
  double pullaway_since_s = 0.0;
  /// Windowed re-match (version 3): the pitch history and its clocks.
  bool history_ready = false;
  AttitudeHistory::State history;
  double travelled_m = 0.0, last_match_t_s = -INFINITY, last_slow_t_s = -INFINITY;
  /// Guard particle filter (version 4): its particles and random stream, or
  /// none (guard_ready false: a restore draws it anew around the best
  /// hypothesis — what a hand-over too big for 4096 bytes does).
  bool guard_ready = false;
  GuardFilter::State guard;
  double guard_disagree_since_s = NAN, guard_corrected_t_s = -INFINITY, guard_confident_t_s = NAN;
  bool guard_independent = false;  ///< the drive started from a known position (or a fix past its probation): its guard may end a search
  bool guard_pending = false;  ///< a wide start's guard, drawn once the bank tracks
  /// Figures the tracker derives from the map: a restore on another map is refused.
  std::uint64_t map_segments = 0;
  double pitch_change_per_m = 0.0;
  std::vector<double> detail_var;
  /// Version 7: the time of the last attitude sample and the covariance
  /// matching's windows and scale.
  double t_att_s = NAN;
  double adapt_nu2 = 0.0, adapt_hph = 0.0, adapt_rest = 0.0, adapt_white = 0.0, adapt_weight = 0.0;
  double r_scale = 1.0;
  std::uint32_t last_nis_dof = 1;
};

/// Versioned, CRC-checked bytes of `s`.
std::vector<std::uint8_t> encode_tracker_snapshot(const TrackerSnapshot& s);
/// Parses bytes from encode_tracker_snapshot(); any damage (truncation, bad
/// CRC, other version, counts out of range, trailing bytes) is an error
/// naming it. Consistency with a map is checked by TerrainTracker::restore().
Result<TrackerSnapshot> decode_tracker_snapshot(const std::uint8_t* data, std::size_t size);

}  // namespace terraloc
