// ISO 8608 roughness generation by harmonic superposition.
#include "map/road_roughness.hpp"

#include <cctype>
#include <cmath>
#include <numbers>

namespace terraloc {
namespace {

/// ∫_{a}^{b} g0 (n/n0)^−w dn.
double psd_integral(double g0, double n0, double w, double a, double b) {
  if (std::fabs(w - 1.0) < 1e-12) return g0 * n0 * std::log(b / a);
  return g0 * std::pow(n0, w) * (std::pow(b, 1.0 - w) - std::pow(a, 1.0 - w)) / (1.0 - w);
}

}  // namespace

std::optional<RoughnessClass> parse_roughness_class(const std::string& s) {
  if (s.size() != 1) return std::nullopt;
  switch (std::toupper(static_cast<unsigned char>(s[0]))) {
    case 'A': return RoughnessClass::A;
    case 'B': return RoughnessClass::B;
    case 'C': return RoughnessClass::C;
    case 'D': return RoughnessClass::D;
    case 'E': return RoughnessClass::E;
    default: return std::nullopt;
  }
}

char roughness_class_letter(RoughnessClass c) { return static_cast<char>('A' + static_cast<int>(c)); }

double iso8608_gd_n0(RoughnessClass c) {
  // ISO 8608:2016 Table 1, geometric mean of each class: 16 · 4^k · 10⁻⁶ m³.
  return 16e-6 * std::pow(4.0, static_cast<int>(c));
}

Status RoughnessOptions::IsValid() const {
  auto bad = [&](const char* m) {
    return Error{m};
  };
  if (!(n0 > 0) || !std::isfinite(n0)) return bad("n0 must be > 0");
  if (!(waviness > 0) || !std::isfinite(waviness)) return bad("waviness must be > 0");
  if (!(n_min > 0) || !(n_max > n_min) || !std::isfinite(n_max)) return bad("need 0 < n_min < n_max");
  if (components < 1 || components > 100000) return bad("components must be in [1, 100000]");
  if (!(gd_scale >= 0) || !std::isfinite(gd_scale)) return bad("gd_scale must be ≥ 0");
  if (!(period_m >= 0) || !std::isfinite(period_m)) return bad("period_m must be ≥ 0");
  return Status::Ok();
}

double RoughnessProfile::band_variance(const RoughnessOptions& o) {
  return psd_integral(o.gd_scale * iso8608_gd_n0(o.road_class), o.n0, o.waviness, o.n_min, o.n_max);
}

RoughnessProfile::RoughnessProfile(const RoughnessOptions& o, Rng& rng) {
  const double g0 = o.gd_scale * iso8608_gd_n0(o.road_class);
  const double ratio = std::log(o.n_max / o.n_min);
  comps_.reserve(static_cast<std::size_t>(o.components));
  for (int i = 0; i < o.components; ++i) {
    const double a = o.n_min * std::exp(ratio * i / o.components);
    const double b = o.n_min * std::exp(ratio * (i + 1) / o.components);
    // Amplitude from the exact bin power: A²/2 = ∫_bin Gd(n) dn.
    const double amp = std::sqrt(2.0 * psd_integral(g0, o.n0, o.waviness, a, b));
    double f = a * std::exp(rng.uniform() * std::log(b / a));
    if (o.period_m > 0) f = std::max(1.0, std::round(f * o.period_m)) / o.period_m;
    const double phase = rng.uniform(0.0, 2.0 * std::numbers::pi);
    comps_.push_back({amp, f, phase});
  }
}

double RoughnessProfile::elevation(double s) const {
  double z = 0.0;
  for (const auto& c : comps_) z += c.amp * std::cos(2.0 * std::numbers::pi * c.freq * s + c.phase);
  return z;
}

void RoughnessProfile::add_grid(const std::vector<Component>& comps, double s0, double h,
                                std::size_t n, double* out) {
  constexpr std::size_t kAnchor = 512;
  for (const auto& c : comps) {
    const double w = 2.0 * std::numbers::pi * c.freq;
    const double cd = std::cos(w * h), sd = std::sin(w * h);
    for (std::size_t k0 = 0; k0 < n; k0 += kAnchor) {
      const double th = w * (s0 + static_cast<double>(k0) * h) + c.phase;
      double cr = std::cos(th), sr = std::sin(th);
      const std::size_t k1 = std::min(n, k0 + kAnchor);
      for (std::size_t k = k0; k < k1; ++k) {
        out[k] += c.amp * cr;
        const double cn = cr * cd - sr * sd;
        sr = sr * cd + cr * sd;
        cr = cn;
      }
    }
  }
}

void RoughnessProfile::elevation_grid(double s0, double h, std::size_t n,
                                      std::vector<double>* out) const {
  const std::size_t base = out->size();
  out->resize(base + n, 0.0);
  add_grid(comps_, s0, h, n, out->data() + base);
}

void RoughnessProfile::add_wheelbase_difference_grid(double s0, double h, std::size_t n, double L,
                                                     double* out) const {
  // cos(θ + πnL) − cos(θ − πnL) = −2 sin(πnL) sin θ = −2 sin(πnL) cos(θ − π/2).
  std::vector<Component> d;
  d.reserve(comps_.size());
  for (const auto& c : comps_)
    d.push_back({-2.0 * c.amp * std::sin(std::numbers::pi * c.freq * L), c.freq,
                 c.phase - 0.5 * std::numbers::pi});
  add_grid(d, s0, h, n, out);
}

}  // namespace terraloc
