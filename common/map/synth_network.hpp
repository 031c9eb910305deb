// Synthetic road networks (test-track loop, street grid, random road graph)
// with synthetic attitude profiles, and the built-in default map.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "map/synth_profile.hpp"

namespace terraloc {

enum class NetworkKind { Loop, Grid, Random };
std::optional<NetworkKind> parse_network_kind(const std::string& s);

/// Everything that determines a synthetic map; same options, same map.
struct NetworkOptions {
  NetworkKind kind = NetworkKind::Grid;
  // Loop: an oval (two straights, two semicircles of radius length/8), one node.
  double loop_length_m = 2000.0;
  bool loop_two_way = false;
  // Grid: rows × cols blocks, (rows+1)(cols+1) intersections, two-way streets.
  int rows = 3;
  int cols = 3;
  double block_m = 300.0;
  // Random: jittered lattice of intersections ~edge_m apart, a random spanning
  // tree plus extra streets until total_length_m() reaches the target; two-way,
  // gently curved.
  double random_total_length_m = 50000.0;  ///< target sum over directed segments
  double random_edge_m = 400.0;

  ProfileSynthOptions profile;  ///< grade, roughness, roll
  double node_grade_limit = 0.03;    ///< max gradient of the terrain field setting node elevations
  double terrain_wavelength_m = 3000.0;
  double base_elevation_m = 300.0;
  GeoOrigin origin{40.8631, -77.8350, 330.0};  ///< geodetic origin of the local frame
  std::uint64_t seed = 1;

  Status IsValid() const;
};

/// Builds the network and synthesises every road's profiles. Deterministic per options.
Result<AttitudeMap> synth_network(const NetworkOptions& opt);

/// Options of default_map(): a 3×3-block street grid (4×4 intersections,
/// 300 m blocks, two-way: 24 roads, 48 directed segments, 14.4 km directed),
/// ISO 8608 class B roughness, 0.5 m spacing, wheelbase 2.7 m, roll enabled,
/// seed 1, origin 40.8631° N 77.8350° W 330 m.
NetworkOptions default_map_options();

/// The built-in map (no file needed), deterministic.
AttitudeMap default_map();

}  // namespace terraloc
