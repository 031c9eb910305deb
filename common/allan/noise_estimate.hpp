// IEEE Std 952 noise-parameter extraction from an Allan deviation curve:
// angle random walk N, bias instability B, rate random walk K, correlation Tc.
#pragma once

#include <string>
#include <vector>

#include "allan/allan_deviation.hpp"
#include "core/status.hpp"

namespace terraloc::allan {

/// √(2 ln 2 / π): the flicker floor σ_flat = 0.6643·B (IEEE Std 952-1997,
/// Annex C). The seed's Eq. 6 prints 0.6648; 0.6643 is the exact value.
inline constexpr double kFlickerFloorFactor = 0.66429;
/// τ_peak ≈ 1.89·Tc for the ADEV of a first-order Gauss–Markov process.
inline constexpr double kGaussMarkovPeakFactor = 1.89;

/// Options of `characterize`.
struct Options {
  AllanOptions allan;                 ///< τ grid, cluster rule, confidence level
  double slope_tolerance = 0.1;       ///< |local slope ∓ ½| allowed in the N / K regions
  double hump_margin = 0.05;          ///< peak must exceed the neighbouring minima by this fraction
  double lowpass_window_s = 1.0;      ///< block-average length before the autocorrelation
  int tc_segments = 8;                ///< segments for the rough Tc interval (0/1 = none)

  /// True when usable; otherwise `why` names the bad field.
  Status IsValid() const;
};

/// A value with a confidence interval and the τ where it was read.
struct Estimate {
  bool present = false;
  double value = 0.0;
  double lo = 0.0;
  double hi = 0.0;
  double tau_s = 0.0;  ///< where read (N: 1 s, K: 3 s, B: τ of the flat/peak point)
  double tau_from_s = 0.0, tau_to_s = 0.0;  ///< fitted region (N, K)
};

/// How B was read.
enum class BiasKind {
  kHump,        ///< local maximum of a Gauss–Markov hump
  kFloor,       ///< interior minimum (flicker floor)
  kUpperBound,  ///< curve still falling at the longest τ: B ≤ value
};

/// The characterization of one gyro axis. Units: N in °/√s, B in °/s,
/// K in °/s/√s, Tc in s (when the rate is in °/s).
struct NoiseEstimate {
  Estimate N;             ///< σ at τ = 1 s of the fitted −½ line
  Estimate B;             ///< σ_flat / 0.6643
  BiasKind B_kind = BiasKind::kUpperBound;
  double sigma_flat = 0;  ///< the ADEV value B was read from
  Estimate K;             ///< σ at τ = 3 s of the fitted +½ line (absent if none)
  Estimate Tc;            ///< autocorrelation 1/e lag (absent on failure)
  Estimate Tc_allan_peak; ///< τ_peak / 1.89 (present only with a hump)
  std::string Tc_note;    ///< why Tc is absent, if it is
  AllanCurve curve;       ///< the overlapping ADEV used

  /// A few lines: N, B, K, Tc with intervals and read points.
  std::string BriefReport() const;
};

/// Computes the overlapping ADEV of `rate` (sample interval dt) and reads the
/// IEEE Std 952 parameters from it (rules in docs/SCIENCE.md):
/// N: fixed-slope −½ fit (EDF-weighted, log domain) over the longest run of
///    points whose local slope is within tolerance of −½, read at τ = 1 s;
/// B: hump maximum (quadratic fit in log-log around it) or flicker floor;
/// K: fixed-slope +½ fit over the longest +½ run beyond the hump/floor, at 3 s;
/// Tc: autocorrelation 1/e lag, and τ_peak/1.89 as a cross-check.
Result<NoiseEstimate> characterize(const std::vector<double>& rate, double dt_s, const Options& opt);

/// Reads the parameters from an existing curve (Tc from the peak only).
Result<NoiseEstimate> extract_parameters(const AllanCurve& curve, const Options& opt);

}  // namespace terraloc::allan
