// Survey import: turns GPS drive logs (CSV) into a terrain attitude map, one
// one-way segment per drive, with the geodetic origin at the first fix.
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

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
  double elevation_sigma_m = 8.0;     ///< Gaussian smoothing of elevation along s (GPS noise, 0.1 m steps)
  /// With a quality column: a failing row still gives its position to the
  /// road's geometry and length (a float GNSS solution is decimetres off,
  /// its attitude degrees), only its pitch and roll are dropped. False: the
  /// row is dropped whole and its stretch bridged by a straight line.
  bool quality_keeps_position = true;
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

  bool IsValid(std::string* why) const;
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
/// Errors name the file, the 1-based data row and the column.
Result<SurveyImport> import_surveys(const std::vector<std::string>& csv_paths, const SurveyOptions& opt);

}  // namespace terraloc
