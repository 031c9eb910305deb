// Synthetic attitude profiles of one road: smooth grade + ISO 8608 roughness
// seen through a wheelbase as pitch, cross-slope as roll; and perturbed
// realisations of a mapped road for drive simulation.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/random.hpp"
#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "map/road_roughness.hpp"

namespace terraloc {

/// How one road's elevation and attitude are synthesised.
struct ProfileSynthOptions {
  RoughnessOptions roughness;        ///< ISO 8608 class and band
  double spacing_m = 0.5;            ///< nominal profile sample spacing
  double wheelbase_m = 2.7;          ///< pitch(s) = atan((z(s+L/2) − z(s−L/2)) / L)
  double max_grade = 0.06;           ///< design-rule limit on |dz/ds| of the smooth part
  double grade_variation = 0.025;    ///< peak grade of the smooth undulations
  double grade_wavelength_m = 300.0; ///< shortest wavelength of the grade undulations
  bool with_roll = false;            ///< synthesise a roll profile
  double crown_cross_slope = 0.02;   ///< normal crown cross slope (2 %)
  double max_superelevation = 0.06;  ///< bank limit on curves
  double design_speed_mps = 13.9;    ///< superelevation e = v² κ / g, clamped
  double roll_noise_deg = 0.15;      ///< std of the smooth cross-slope irregularity
  bool keep_elevation = false;       ///< also return z at the sample points

  Status IsValid() const;
};

/// Profiles of one road in its forward direction, sampled at
/// s_k = k·length/(n−1), k = 0..n−1 with n = round(length/spacing)+1.
struct RoadProfile {
  double length_m = 0.0;
  std::vector<float> pitch_deg;
  std::vector<float> roll_deg;     ///< empty unless with_roll
  std::vector<double> elevation_m; ///< empty unless keep_elevation
};

/// Synthesises a road along `polyline` from elevation z_start to z_end.
/// Elevation: z(s) = z_start + (z_end − z_start) s/L + Σ_k b_k sin(kπ s/L)
/// (undulations of wavelength ≥ grade_wavelength_m, scaled so the smooth
/// grade stays within max_grade) + roughness with its end values removed (so
/// roads meet at intersections). `closed` makes everything periodic in L.
RoadProfile synth_road_profile(const std::vector<Eigen::Vector2d>& polyline, double z_start,
                               double z_end, bool closed, const ProfileSynthOptions& opt, Rng& rng);

/// Which synthetic "true road" a drive runs on: how far the road as driven
/// departs from its map.
enum class RoadMismatch {
  kIsoRoughness,     ///< "iso": an independent ISO 8608 component (~0.02° RMS pitch)
  kSurveyedHighway,  ///< "surveyed": the two-part Gauss–Markov mismatch of real passes (~0.32°)
};
std::string_view to_string(RoadMismatch r);
/// "iso" or "surveyed"; nullopt otherwise.
std::optional<RoadMismatch> parse_road_mismatch(std::string_view name);

/// The map is never exactly the road: parameters of a "true road" realisation.
///
/// Two components, both added in the canonical direction of a segment pair
/// (a reverse segment gets the same physical perturbation, reversed in s and
/// negated) and deterministic per (seed, road):
///  - an independent ISO 8608 roughness realisation seen through the
///    wheelbase (lane offset and map-building error on a very good map); and
///  - a calibrated mismatch: two first-order Gauss–Markov processes in
///    distance, E[x(s) x(s+τ)] = σ² exp(−|τ|/L), added to the pitch. Fitted
///    on the I-376 passes (bench/mismatch_gm_fit.py): what one pass of a
///    surveyed highway differs from another by. Off (σ = 0) by default.
struct PerturbOptions {
  RoughnessClass road_class = RoughnessClass::B;
  /// Std of the independent roughness component relative to the class's
  /// (0.2 → an extra 4 % of the class PSD: lane offset and map-building error).
  double independent_fraction = 0.2;
  double n_min = 0.01, n_max = 10.0;  ///< band of the independent component [cycles/m]
  int components = 96;
  double wheelbase_m = 2.7;
  double roll_noise_deg = 0.05;       ///< independent white roll error per sample (if roll)
  double pitch_bias_deg = 0.0;        ///< constant map pitch error (e.g. survey bias)
  double gm_short_std_deg = 0.0;      ///< short Gauss–Markov part of the pitch mismatch [deg]
  double gm_short_length_m = 33.0;    ///< its correlation length [m]
  double gm_long_std_deg = 0.0;       ///< long Gauss–Markov part (a slowly varying offset) [deg]
  double gm_long_length_m = 1250.0;   ///< its correlation length [m]

  /// Today's default: the ISO 8608 component only (== PerturbOptions{}).
  static PerturbOptions iso_roughness();
  /// The calibrated real-road mismatch: no ISO component, 0.28° over 30 m +
  /// 0.16° over 500 m (0.32° RMS): the fit of the 13:15 vs 13:48 eastbound
  /// I-376 pair, the closest of the passes (the others differ by 0.40–0.55°,
  /// with the long part's length ill-determined by a 12 km record:
  /// docs/study/road-dominates.md).
  static PerturbOptions surveyed_highway();
  static PerturbOptions preset(RoadMismatch r);

  /// The measurement model a survey of this road would carry: offset = the
  /// long part, white = the short part; known iff either part is non-zero
  /// (for apply_road_model() in offline runs on a map with none of its own).
  MismatchModel mismatch_model() const;

  Status IsValid() const;
};

/// Pitch (and roll) samples of the "true" road under segment `id`: the map's
/// samples plus an independent roughness realisation seen through the
/// wheelbase plus the Gauss–Markov parts (if any). Deterministic per (seed, road); a segment and its reverse get
/// the same physical perturbation (reversed in s, negated).
RoadProfile perturbed_profile(const AttitudeMap& map, SegmentId id, const PerturbOptions& opt,
                              std::uint64_t seed);

/// The whole map with every segment replaced by perturbed_profile(): the road
/// a simulated vehicle drives, with the map's topology and geometry.
Result<AttitudeMap> perturbed_map(const AttitudeMap& map, const PerturbOptions& opt,
                                  std::uint64_t seed);

}  // namespace terraloc
