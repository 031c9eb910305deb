// Road profile synthesis (grade + roughness + cross slope) and perturbation.
#include "map/synth_profile.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "map/map_builder.hpp"

namespace terraloc {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kG = 9.80665;

/// Adds a stationary first-order Gauss–Markov process in distance to x (grid
/// step h): x₀ ~ N(0, σ²), x_{k+1} = a x_k + σ √(1 − a²) w_k, a = exp(−h/L),
/// so E[x(s) x(s+τ)] = σ² exp(−|τ|/L) exactly at the grid lags.
void add_gauss_markov(double sigma, double length_m, double h, Rng& rng, std::vector<double>& x) {
  if (!(sigma > 0) || x.empty()) return;
  const double a = std::exp(-h / length_m);
  const double q = sigma * std::sqrt(std::max(0.0, 1.0 - a * a));
  double v = sigma * rng.normal();
  for (auto& xi : x) {
    xi += v;
    v = a * v + q * rng.normal();
  }
}

struct Polyline {
  const std::vector<Eigen::Vector2d>& p;
  std::vector<double> cs;
  explicit Polyline(const std::vector<Eigen::Vector2d>& pts) : p(pts), cs(pts.size(), 0.0) {
    for (std::size_t i = 1; i < p.size(); ++i) cs[i] = cs[i - 1] + (p[i] - p[i - 1]).norm();
  }
  double length() const { return cs.back(); }
  /// Heading [rad] of the edge containing s (s clamped).
  double heading(double s) const {
    const auto it = std::upper_bound(cs.begin(), cs.end(), std::clamp(s, 0.0, length()));
    std::size_t i = std::clamp<std::size_t>(static_cast<std::size_t>(it - cs.begin()), 1, p.size() - 1) - 1;
    const Eigen::Vector2d d = p[i + 1] - p[i];
    return std::atan2(d.y(), d.x());
  }
};

double wrap_pi(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

}  // namespace

Status ProfileSynthOptions::IsValid() const {
  auto bad = [&](const char* m) {
    return Error{m};
  };
  if (Status st = roughness.IsValid(); !st) return st;
  if (!(spacing_m >= 0.01 && spacing_m <= 100.0)) return bad("spacing must be in [0.01, 100] m");
  if (!(wheelbase_m > 0.1 && wheelbase_m < 20.0)) return bad("wheelbase must be in (0.1, 20) m");
  if (!(max_grade > 0 && max_grade < 0.5)) return bad("max_grade must be in (0, 0.5)");
  if (!(grade_variation >= 0 && grade_variation <= max_grade)) return bad("grade_variation must be in [0, max_grade]");
  if (!(grade_wavelength_m >= 10.0)) return bad("grade_wavelength must be ≥ 10 m");
  if (!(std::fabs(crown_cross_slope) < 0.2 && max_superelevation >= 0 && max_superelevation < 0.2))
    return bad("cross slopes must be below 20 %");
  if (!(design_speed_mps >= 0 && roll_noise_deg >= 0)) return bad("speed and roll noise must be ≥ 0");
  return Status::Ok();
}

RoadProfile synth_road_profile(const std::vector<Eigen::Vector2d>& polyline, double z_start,
                               double z_end, bool closed, const ProfileSynthOptions& opt, Rng& rng) {
  const Polyline pl(polyline);
  const double L = pl.length();
  const std::size_t n = static_cast<std::size_t>(std::max(1.0, std::round(L / opt.spacing_m))) + 1;
  const double h = L / static_cast<double>(n - 1);
  RoadProfile out;
  out.length_m = L;

  // Smooth grade: linear part plus undulations sin(kπ s/L), k ≤ 2L/λ_min (even k only
  // when closed so the loop's elevation and grade are periodic).
  const double g_lin = closed ? 0.0 : (z_end - z_start) / L;
  const int kmax = std::max(1, static_cast<int>(2.0 * L / opt.grade_wavelength_m));
  std::vector<std::pair<int, double>> bumps;
  double peak = 0.0;
  for (int k = closed ? 2 : 1; k <= std::max(kmax, closed ? 2 : 1); k += closed ? 2 : 1) {
    const double b = rng.normal() / k;  // redder spectrum: long undulations dominate
    bumps.emplace_back(k, b);
    peak += std::fabs(b) * k * std::numbers::pi / L;
  }
  const double allowed = std::max(0.0, std::min(opt.grade_variation, opt.max_grade - std::fabs(g_lin)));
  const double scale = peak > 0 ? allowed * rng.uniform(0.4, 1.0) / peak : 0.0;
  for (auto& kb : bumps) kb.second *= scale;
  auto z_smooth = [&](double s) {
    double z = z_start + g_lin * s;
    for (const auto& [k, b] : bumps) z += b * std::sin(k * std::numbers::pi * s / L);
    return z;
  };

  // Roughness with its end values removed (linear correction) unless periodic.
  RoughnessOptions ro = opt.roughness;
  if (closed) ro.period_m = L;
  const RoughnessProfile rough(ro, rng);
  const double r0 = closed ? 0.0 : rough.elevation(0.0);
  const double r_slope = closed ? 0.0 : (rough.elevation(L) - r0) / L;

  std::vector<double> dz(n, 0.0);
  rough.add_wheelbase_difference_grid(0.0, h, n, opt.wheelbase_m, dz.data());
  const double half = 0.5 * opt.wheelbase_m;
  out.pitch_deg.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double s = static_cast<double>(k) * h;
    const double d = dz[k] - r_slope * opt.wheelbase_m + z_smooth(s + half) - z_smooth(s - half);
    out.pitch_deg[k] = static_cast<float>(std::atan(d / opt.wheelbase_m) * kRadToDeg);
  }
  if (opt.keep_elevation) {
    rough.elevation_grid(0.0, h, n, &out.elevation_m);
    for (std::size_t k = 0; k < n; ++k) {
      const double s = static_cast<double>(k) * h;
      out.elevation_m[k] += z_smooth(s) - r0 - r_slope * s;
    }
  }
  if (opt.with_roll) {
    // Cross slope: crown, replaced by superelevation e = v²κ/g on curves
    // (AASHTO Green Book point-mass formula), plus a smooth irregularity.
    RoughnessOptions rn;
    rn.n_min = 1.0 / 200.0;
    rn.n_max = 1.0 / 20.0;
    rn.components = 24;
    rn.waviness = 1.0;
    rn.period_m = closed ? L : 0.0;
    const RoughnessProfile irregular(rn, rng);
    const double irr_scale = opt.roll_noise_deg / std::sqrt(RoughnessProfile::band_variance(rn));
    std::vector<double> irr;
    irregular.elevation_grid(0.0, h, n, &irr);
    out.roll_deg.resize(n);
    const double ds = 5.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double s = static_cast<double>(k) * h;
      const double kappa = wrap_pi(pl.heading(s + ds) - pl.heading(s - ds)) / (2.0 * ds);
      const double e = std::clamp(opt.design_speed_mps * opt.design_speed_mps * kappa / kG,
                                  -opt.max_superelevation, opt.max_superelevation);
      const double cross = std::fabs(e) > std::fabs(opt.crown_cross_slope) ? -e : opt.crown_cross_slope;
      out.roll_deg[k] = static_cast<float>(std::atan(cross) * kRadToDeg + irr_scale * irr[k]);
    }
  }
  return out;
}

std::string_view to_string(RoadMismatch r) {
  return r == RoadMismatch::kSurveyedHighway ? "surveyed" : "iso";
}

std::optional<RoadMismatch> parse_road_mismatch(std::string_view name) {
  if (name == "iso") return RoadMismatch::kIsoRoughness;
  if (name == "surveyed") return RoadMismatch::kSurveyedHighway;
  return std::nullopt;
}

PerturbOptions PerturbOptions::iso_roughness() { return PerturbOptions{}; }

PerturbOptions PerturbOptions::surveyed_highway() {
  PerturbOptions o;
  o.independent_fraction = 0.0;  // the short part holds the short-wave mismatch too
  o.gm_short_std_deg = 0.28;
  o.gm_short_length_m = 30.0;
  o.gm_long_std_deg = 0.16;
  o.gm_long_length_m = 500.0;
  return o;
}

PerturbOptions PerturbOptions::preset(RoadMismatch r) {
  return r == RoadMismatch::kSurveyedHighway ? surveyed_highway() : iso_roughness();
}

MismatchModel PerturbOptions::mismatch_model() const {
  MismatchModel m;
  m.known = gm_short_std_deg > 0 || gm_long_std_deg > 0;
  if (!m.known) return m;
  m.offset_std_deg = gm_long_std_deg;
  m.offset_length_m = gm_long_length_m;
  m.white_std_deg = gm_short_std_deg;
  m.white_length_m = gm_short_length_m;
  return m;
}

Status PerturbOptions::IsValid() const {
  auto bad = [&](const char* m) {
    return Error{m};
  };
  if (!(independent_fraction >= 0 && independent_fraction <= 2)) return bad("independent_fraction must be in [0, 2]");
  if (!(n_min > 0 && n_max > n_min)) return bad("need 0 < n_min < n_max");
  if (components < 1) return bad("components must be ≥ 1");
  if (!(wheelbase_m > 0.1)) return bad("wheelbase must be > 0.1 m");
  if (!(roll_noise_deg >= 0) || !std::isfinite(pitch_bias_deg)) return bad("bad roll noise / pitch bias");
  if (!(gm_short_std_deg >= 0 && gm_short_std_deg <= 10) || !(gm_long_std_deg >= 0 && gm_long_std_deg <= 10))
    return bad("Gauss–Markov stds must be in [0, 10] deg");
  if (!(gm_short_length_m > 0 && gm_short_length_m < 1e7) || !(gm_long_length_m > 0 && gm_long_length_m < 1e7))
    return bad("Gauss–Markov correlation lengths must be in (0, 1e7) m");
  return Status::Ok();
}

RoadProfile perturbed_profile(const AttitudeMap& map, SegmentId id, const PerturbOptions& opt,
                              std::uint64_t seed) {
  const Segment& seg = map.segment(id);
  const SegmentId canon = seg.reverse == kNoSegment ? id : std::min(id, seg.reverse);
  const bool flipped = canon != id;
  const auto p = map.pitch_samples(id);
  const auto r = map.roll_samples(id);
  const std::size_t n = p.size();
  const double h = seg.spacing_m;

  Rng rng = Rng::stream(seed, canon);
  // The Gauss–Markov parts draw from a stream of their own, so the ISO
  // component and the roll noise are those of today's default whatever they are.
  std::vector<double> gm;  // in the canonical direction's s
  const bool with_gm = opt.gm_short_std_deg > 0 || opt.gm_long_std_deg > 0;
  if (with_gm) {
    gm.assign(n, 0.0);
    Rng grng = Rng::stream(seed ^ 0x6A09E667F3BCC909ULL, canon);
    add_gauss_markov(opt.gm_short_std_deg, opt.gm_short_length_m, h, grng, gm);
    add_gauss_markov(opt.gm_long_std_deg, opt.gm_long_length_m, h, grng, gm);
  }
  RoughnessOptions ro;
  ro.road_class = opt.road_class;
  ro.gd_scale = opt.independent_fraction * opt.independent_fraction;
  ro.n_min = opt.n_min;
  ro.n_max = opt.n_max;
  ro.components = opt.components;
  const RoughnessProfile extra(ro, rng);
  std::vector<double> dz(n, 0.0);  // in the canonical direction's s
  extra.add_wheelbase_difference_grid(0.0, h, n, opt.wheelbase_m, dz.data());

  RoadProfile out;
  out.length_m = seg.length_m;
  out.pitch_deg.resize(n);
  const double sign = flipped ? -1.0 : 1.0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t kc = flipped ? n - 1 - k : k;
    const double t = std::tan(p[k] / kRadToDeg) + sign * dz[kc] / opt.wheelbase_m;
    double pitch = std::atan(t) * kRadToDeg + sign * opt.pitch_bias_deg;
    if (with_gm) pitch += sign * gm[kc];
    out.pitch_deg[k] = static_cast<float>(pitch);
  }
  if (!r.empty()) {
    std::vector<double> e(n);
    for (auto& v : e) v = opt.roll_noise_deg * rng.normal();
    out.roll_deg.resize(n);
    for (std::size_t k = 0; k < n; ++k)
      out.roll_deg[k] = static_cast<float>(r[k] + sign * e[flipped ? n - 1 - k : k]);
  }
  return out;
}

Result<AttitudeMap> perturbed_map(const AttitudeMap& map, const PerturbOptions& opt,
                                  std::uint64_t seed) {
  if (const Status st = opt.IsValid(); !st) return Error{"perturbation options: " + st.error()};
  MapBuilder b(map.origin(), map.nominal_spacing_m());
  for (NodeId i = 0; i < map.node_count(); ++i) b.add_node(map.node_xy(i));
  for (SegmentId i = 0; i < map.segment_count(); ++i) {
    const Segment& s = map.segment(i);
    RoadProfile rp = perturbed_profile(map, i, opt, seed);
    SegmentSpec spec;
    spec.start = s.start;
    spec.end = s.end;
    const auto poly = map.polyline(i);
    spec.polyline.assign(poly.begin(), poly.end());
    spec.pitch_deg = std::move(rp.pitch_deg);
    spec.roll_deg = std::move(rp.roll_deg);
    spec.name = s.name;
    spec.length_m = s.length_m;
    auto r = b.add_segment(spec);
    if (!r) return Error{r.error()};
  }
  for (SegmentId i = 0; i < map.segment_count(); ++i) {
    const SegmentId rv = map.segment(i).reverse;
    if (rv != kNoSegment && rv > i) b.pair_reverse(i, rv);
  }
  return b.build();
}

}  // namespace terraloc
