// Tracking a recorded drive offline: the same tracker as the server, fed a
// logged attitude series, scored against the log's own GNSS track projected
// onto the map (`terraloc track --log`).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "core/status.hpp"
#include "io/attitude_log.hpp"
#include "map/attitude_map.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

/// A point of the map: segment, distance along it, distance off its centreline.
struct MapPosition {
  SegmentId segment = kNoSegment;
  double s_m = 0.0;
  double lateral_m = 0.0;
};

/// Projects geodetic positions onto the nearest segment centreline of a map
/// (GeographicLib::LocalCartesian at the map's origin, then point-to-polyline).
class MapProjector {
 public:
  explicit MapProjector(const AttitudeMap& map);
  /// Nearest centreline point within max_lateral_m (nullopt: none that close).
  /// With a heading (unit east/north vector of travel), segments whose local
  /// direction points against it are skipped (the other lane of a two-way road).
  std::optional<MapPosition> project(LatLon p, double max_lateral_m, const Eigen::Vector2d* heading = nullptr) const;
  /// Local ENU east/north of a geodetic position.
  Eigen::Vector2d to_xy(LatLon p) const;

 private:
  const AttitudeMap* map_;
};

/// Signed along-road error true − estimated [m] between two map positions:
/// the difference of s on one segment, through the shared node on adjacent
/// ones, the straight-line distance otherwise.
double along_road_difference(const AttitudeMap& map, const MapPosition& truth, SegmentId est_seg, double est_s);

struct RecordedStart {
  SegmentId segment = 0;
  double s_m = 0.0, sigma_s_m = 5.0;  ///< the server's start-hint defaults
  double v_mps = 0.0, sigma_v_mps = 2.0;
};

struct RecordedRunOptions {
  TrackerOptions tracker;           ///< with the sensor's error models (tracker_options_for)
  double rate_hz = 10.0;            ///< declared sample rate: the start time is first t − 1/rate, as the server's
  bool unknown_start = false;
  /// Known start; nullopt with a truth track: its first point on the map
  /// (earlier rows are skipped) and the speed there (odometer column, else
  /// the truth track's).
  std::optional<RecordedStart> start;
  bool use_odometer = true;         ///< feed speed_mps when the log has it
  bool use_roll = true;             ///< feed roll_deg when the log has it
  std::uint64_t seed = 1;           ///< unknown start: the particle search's seed
  double max_lateral_m = 5.0;       ///< truth points farther from the map are not scored
  double lost_error_m = 50.0;       ///< final |e| above this (or no fix) = lost (the study's rule)
  bool keep_series = false;
};

struct RecordedSeriesPoint {
  double t_s = 0.0;
  double error_m = NAN;             ///< true − estimated; NaN when not scored
  double sigma_m = 0.0, v_est_mps = 0.0, v_true_mps = NAN, s_est_m = 0.0, s_true_m = NAN;
  SegmentId segment_est = kNoSegment, segment_true = kNoSegment;
  TrackStatus status = TrackStatus::kInitializing;
  SampleVerdict verdict = SampleVerdict::kAccepted;
  double nis = 0.0, nis_average = 0.0, r_scale = 1.0, offset_deg = 0.0, odometer_scale = 0.0;
  std::size_t hypotheses = 0;
};

struct RecordedRunResult {
  std::size_t samples = 0, scored = 0;
  std::size_t skipped_before_map = 0;  ///< known start from the truth: rows before it first meets the map on a row with attitude
  double distance_m = 0.0;          ///< along the truth track, first to last scored point
  double median_abs_error_m = NAN, p95_abs_error_m = NAN, mean_abs_error_m = NAN, max_abs_error_m = NAN;
  double rms_error_m = NAN, final_abs_error_m = NAN;
  bool converged = false, lost = false;
  double converged_after_m = 0.0, converged_after_s = 0.0;  ///< unknown start: driven before the first fix
  /// Consistency: mean NEES of s (1 dof) over scored samples, mean NIS per
  /// measurement dimension over updates, and the share of each inside its
  /// two-sided 95 % χ² band.
  double nees_mean = NAN, nis_mean = NAN, nees_in_band = NAN, nis_in_band = NAN;
  double tracking_fraction = 0.0;   ///< share of scored samples with status tracking
  /// Share of the samples whose measurement model fits (the adapted noise
  /// scale inside its limits, TrackEstimate::model_fits).
  double model_fit_fraction = 1.0;
  TrackerCounters counters;
  std::vector<RecordedSeriesPoint> series;
};

/// The tracker sample a log row becomes (the same the server builds from a
/// vehicle's sample): roll and speed only when wanted and present.
AttitudeSample to_sample(const io::AttitudeLogRow& r, bool use_roll, bool use_odometer);

/// Runs the tracker over the log. Without a truth track nothing is scored
/// (the series still holds every estimate). Deterministic per options.
Result<RecordedRunResult> run_recorded(const AttitudeMap& map, const io::AttitudeLog& log,
                                       const RecordedRunOptions& opts);

}  // namespace terraloc
