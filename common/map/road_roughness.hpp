// ISO 8608 road roughness: a seedable sum-of-sinusoids elevation profile whose
// displacement PSD follows the class's Gd(n) over a spatial-frequency band.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/random.hpp"

namespace terraloc {

/// ISO 8608:2016 road classes A (very good) … E (very poor).
enum class RoughnessClass { A, B, C, D, E };

/// Parses "A".."E" (case-insensitive).
std::optional<RoughnessClass> parse_roughness_class(const std::string& s);
char roughness_class_letter(RoughnessClass c);

/// Geometric-mean displacement PSD Gd(n0) of a class at n0 = 0.1 cycles/m, in
/// m³ (ISO 8608:2016, Table 1: A 16, B 64, C 256, D 1024, E 4096 · 10⁻⁶ m³).
double iso8608_gd_n0(RoughnessClass c);

/// Parameters of a generated roughness profile.
struct RoughnessOptions {
  RoughnessClass road_class = RoughnessClass::B;
  double n0 = 0.1;             ///< reference spatial frequency [cycles/m] (ISO 8608)
  double waviness = 2.0;       ///< w in Gd(n) = Gd(n0) (n/n0)^−w (ISO 8608 default)
  double n_min = 0.01;         ///< lowest generated spatial frequency [cycles/m]
  double n_max = 10.0;         ///< highest generated spatial frequency [cycles/m]
  int components = 160;        ///< sinusoids, log-spaced over [n_min, n_max]
  double gd_scale = 1.0;       ///< multiplies Gd (e.g. a small independent error term)
  /// If > 0, frequencies are snapped to multiples of 1/period so the profile
  /// is periodic (a closed loop joins smoothly).
  double period_m = 0.0;

  Status IsValid() const;
};

/// z(s) = Σ_i A_i cos(2π n_i s + φ_i) with A_i = √(2 Gd(n_i) Δn_i), frequencies
/// jittered uniformly inside log-spaced bins and phases uniform — the standard
/// harmonic-superposition road generator (ISO 8608:2016 Annex; Dodds & Robson,
/// J. Sound Vib. 31(2), 1973). Its one-sided PSD equals Gd(n) on average, so
/// Var z = ∫ Gd(n) dn over the band.
class RoughnessProfile {
 public:
  RoughnessProfile() = default;
  RoughnessProfile(const RoughnessOptions& opt, Rng& rng);

  /// Elevation at s [m].
  double elevation(double s_m) const;
  /// Elevations at s0 + k h, k = 0..n−1, appended to out (phasor recurrence,
  /// re-anchored every 512 steps).
  void elevation_grid(double s0_m, double h_m, std::size_t n, std::vector<double>* out) const;
  /// Adds z(s + L/2) − z(s − L/2) at s0 + k h to out[k] (the wheelbase
  /// difference, exact: −2 A sin(π n L) sin(2π n s + φ) per component).
  void add_wheelbase_difference_grid(double s0_m, double h_m, std::size_t n, double wheelbase_m,
                                     double* out) const;
  /// Theoretical variance ∫ Gd(n) dn over [n_min, n_max] of the options [m²].
  static double band_variance(const RoughnessOptions& opt);

 private:
  struct Component {
    double amp, freq, phase;  // m, cycles/m, rad
  };
  static void add_grid(const std::vector<Component>& comps, double s0, double h, std::size_t n,
                       double* out);
  std::vector<Component> comps_;
};

}  // namespace terraloc
