// Survey import: turns GPS drive logs (CSV) into a terrain attitude map, one
// one-way segment per drive, with the geodetic origin at the first fix.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "io/quality_guard.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

/// A survey CSV is at most 1 GiB (the importer holds 56 bytes a row, ~20 M
/// rows: 55 h at 100 Hz), and one drive gives at most 2^23 map samples
/// (max_length_m fits at the default 0.5 m spacing, 419 km at 0.05 m; the
/// import holds about 60 bytes a sample).
inline constexpr std::uintmax_t kMaxSurveyBytes = std::uintmax_t{1} << 30;
inline constexpr std::size_t kMaxSurveySamples = std::size_t{1} << 23;
/// Elevation of a fix (ellipsoidal height): the Dead Sea shore is at about
/// −430 m, the highest roads near 5,800 m; the geoid adds ±110 m.
inline constexpr double kMinElevationM = -1000.0;
inline constexpr double kMaxElevationM = 10000.0;

/// CSV column names. pitch/roll: "" = use "pitch_deg"/"roll_deg" if the
/// header has them; a non-empty name must exist.
struct SurveyColumns {
  std::string time = "t_s";
  std::string lat = "lat_deg";
  std::string lon = "lon_deg";
  std::string elev = "elev_m";
  std::string pitch;
  std::string roll;
  /// Attitude only from rows whose value here is 1 (e.g. "rtk_fixed"); "" = every row.
  std::string quality;
};

struct SurveyOptions {
  SurveyColumns columns;
  double spacing_m = 0.5;             ///< resampling step along arc length
  double min_step_m = 0.3;            ///< fixes closer than this to the last kept one are stationary/duplicates
  double gap_time_s = 1.0;            ///< a time step above this (while moving) is a GPS gap
  double gap_distance_m = 15.0;       ///< a position jump above this is a GPS gap
  double max_gap_m = 1000.0;          ///< gaps up to this are bridged by a straight line (20 s at highway speed); longer ones fail
  /// Consecutive kept fixes farther apart than max_speed_mps·Δt +
  /// position_jitter_m are an error naming the row: 100 m/s (360 km/h) is
  /// beyond any road vehicle, and 5 m covers the position error of a
  /// non-RTK fix and the timestamp jitter of 10 Hz logs (the LTI drive2
  /// has 1.5 m in 10 ms; the I-376 passes at most 5.2 m in 0.1 s). A GPS gap
  /// is bridged only when the vehicle could have driven it.
  double max_speed_mps = 100.0;
  double position_jitter_m = 5.0;
  /// One drive longer than this is refused: a day's driving at highway
  /// speed (the I-376 passes are 12–13 km).
  double max_length_m = 2.0e6;
  double elevation_sigma_m = 8.0;     ///< Gaussian smoothing of elevation along s (GPS noise, 0.1 m steps)
  /// With a quality column: a failing row still gives its position to the
  /// road's geometry and length (a float GNSS solution is decimetres off,
  /// its attitude degrees), only its pitch and roll are dropped. False: the
  /// row is dropped whole and its stretch bridged by a straight line.
  bool quality_keeps_position = true;
  /// With a quality column: a passing row within this many seconds of a
  /// failing one keeps its position but not its attitude
  /// (io/quality_guard.hpp); 0: none.
  double quality_guard_s = io::kDefaultQualityGuardS;
  /// The mismatch model stored in a map made from one pass (several passes
  /// measure their own): what the I-376 passes showed between passes of the
  /// same road (docs/SCIENCE.md "Real roads"): a long-wave offset of 0.2°
  /// over 300 m and 0.25° correlated over 50 m, 0.32° RMS in all (measured
  /// 0.32–0.55°).
  MismatchModel single_pass_mismatch{true, 0.2, 300.0, 0.25, 50.0, 1};
  /// Every file is a pass of the same road: one segment along the first
  /// pass, the others aligned onto it along s (each sample projected onto
  /// its centreline), the pitch averaged, the pass-to-pass variance stored
  /// per sample, and the mismatch model measured from the passes.
  bool merge_passes = false;
  double merge_max_lateral_m = 5.0;   ///< samples of a pass farther from the first pass's centreline are left out
  double merge_max_hole_m = 10.0;     ///< a pass has no pitch where its nearest measured sample is farther than this

  Status IsValid() const;
};

/// A bridged GPS gap.
struct SurveyGap {
  std::size_t row;     ///< 1-based data row after the gap
  double t_s;          ///< time of that row
  double duration_s;   ///< time since the previous kept fix
  double distance_m;   ///< straight-line distance bridged
};

/// What happened to one drive.
struct SurveyReport {
  std::string source;
  std::size_t rows = 0;
  std::size_t kept = 0;
  std::size_t dropped = 0;            ///< stationary or duplicate fixes
  std::size_t dropped_quality = 0;    ///< rows whose quality column was not 1
  std::size_t quality_guarded = 0;    ///< passing rows within quality_guard_s of a failing one: attitude dropped
  std::vector<SurveyGap> gaps;
  double length_m = 0.0;
  double gap_length_m = 0.0;          ///< total bridged distance
  bool pitch_measured = false;        ///< pitch from the log rather than derived from elevation
  bool roll_measured = false;
  double elevation_residual_std_m = 0.0;  ///< std of raw − smoothed elevation at the fixes
};

/// What several passes of one road showed (merge_passes).
struct PassStats {
  std::size_t passes = 0, pairs = 0;
  double pass_to_pass_rms_deg = 0.0;   ///< RMS pitch difference between two passes at the same place
  double coverage = 0.0;               ///< share of the road's samples with at least two passes
  MismatchModel model;                 ///< stored in the map: what a new drive sees against the averaged map
};

struct SurveyImport {
  AttitudeMap map;
  std::vector<SurveyReport> reports;
  PassStats passes;
};

/// Imports one or more drive logs `t_s,lat_deg,lon_deg,elev_m[,pitch_deg,roll_deg]`.
/// Errors name the file, the 1-based data row and the column: a value that
/// is not a number or beyond its bound (lat, lon, elevation, |attitude| < 90°,
/// time), a jump no road vehicle makes, a gap too long to bridge, a drive
/// beyond max_length_m or kMaxSurveySamples, a file that is not a regular
/// file or beyond the limits of io/text_file.hpp.
Result<SurveyImport> import_surveys(const std::vector<std::string>& csv_paths, const SurveyOptions& opt);

}  // namespace terraloc
