// Synthetic networks: oval loop, street grid, random lattice graph; default map.
#include "map/synth_network.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <numbers>
#include <numeric>
#include <stdexcept>

#include "map/map_builder.hpp"

namespace terraloc {
namespace {

using Vec2 = Eigen::Vector2d;
using Poly = std::vector<Vec2>;

/// Smooth terrain height field: a few plane waves whose summed gradient
/// magnitude is bounded by `limit`, so straight roads between nodes have
/// |Δz / distance| ≤ limit.
struct TerrainField {
  struct Wave {
    Vec2 k;
    double amp, phase;
  };
  std::vector<Wave> waves;
  double base = 0.0;
  TerrainField(double base_m, double wavelength, double limit, Rng& rng) : base(base_m) {
    constexpr int kWaves = 4;
    for (int i = 0; i < kWaves; ++i) {
      const double lambda = wavelength * rng.uniform(0.7, 1.5);
      const double dir = rng.uniform(0.0, 2.0 * std::numbers::pi);
      const double kn = 2.0 * std::numbers::pi / lambda;
      const double amp = limit / (kWaves * kn) * rng.uniform(0.5, 1.0);
      waves.push_back({kn * Vec2(std::cos(dir), std::sin(dir)), amp, rng.uniform(0.0, 6.283)});
    }
  }
  double operator()(const Vec2& p) const {
    double z = base;
    for (const auto& w : waves) z += w.amp * std::sin(w.k.dot(p) + w.phase);
    return z;
  }
};

double poly_length(const Poly& p) {
  double l = 0;
  for (std::size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

Poly oval(double length) {
  const double R = length / 8.0;
  const double Ls = 0.5 * (length - 2.0 * std::numbers::pi * R);
  Poly p;
  const int ns = std::max(2, static_cast<int>(Ls / 5.0));
  const int na = std::max(8, static_cast<int>(std::numbers::pi * R / 5.0));
  for (int i = 0; i < ns; ++i) p.emplace_back(Ls * i / ns, 0.0);
  for (int i = 0; i < na; ++i) {
    const double a = -0.5 * std::numbers::pi + std::numbers::pi * i / na;
    p.emplace_back(Ls + R * std::cos(a), R + R * std::sin(a));
  }
  for (int i = 0; i < ns; ++i) p.emplace_back(Ls - Ls * i / ns, 2.0 * R);
  for (int i = 0; i <= na; ++i) {
    const double a = 0.5 * std::numbers::pi + std::numbers::pi * i / na;
    p.emplace_back(R * std::cos(a), R + R * std::sin(a));
  }
  p.back() = Vec2(0.0, 0.0);
  return p;
}

/// A gently curved street between a and b: lateral offset A sin(πt) sampled every ~10 m.
Poly curved(const Vec2& a, const Vec2& b, Rng& rng) {
  const Vec2 d = b - a;
  const Vec2 nrm(-d.y(), d.x());
  const double amp = rng.uniform(-0.08, 0.08);
  const int n = std::max(2, static_cast<int>(d.norm() / 10.0));
  Poly p;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    p.push_back(a + t * d + amp * std::sin(std::numbers::pi * t) * nrm);
  }
  return p;
}

struct Road {
  NodeId a, b;
  Poly poly;
  std::string name;
};

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    parent[a] = b;
    return true;
  }
};

template <typename T>
void shuffle(std::vector<T>& v, Rng& rng) {
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.next_u64() % i]);
}

}  // namespace

std::optional<NetworkKind> parse_network_kind(const std::string& s) {
  if (s == "loop") return NetworkKind::Loop;
  if (s == "grid") return NetworkKind::Grid;
  if (s == "random") return NetworkKind::Random;
  return std::nullopt;
}

Status NetworkOptions::IsValid() const {
  auto bad = [&](const std::string& m) {
    return Error{m};
  };
  if (Status st = profile.IsValid(); !st) return st;
  if (kind == NetworkKind::Loop && !(loop_length_m >= 50.0 && loop_length_m <= 1e6))
    return bad("loop length must be in [50, 1e6] m");
  if (kind == NetworkKind::Grid && (rows < 1 || cols < 1 || rows > 1000 || cols > 1000))
    return bad("grid rows/cols must be in [1, 1000]");
  if (kind == NetworkKind::Grid && !(block_m >= 20.0 && block_m <= 1e5)) return bad("block must be in [20, 1e5] m");
  if (kind == NetworkKind::Random && !(random_edge_m >= 50.0 && random_total_length_m >= 4.0 * random_edge_m &&
                                       random_total_length_m <= 1e8))
    return bad("random network: need edge ≥ 50 m and 4·edge ≤ total length ≤ 1e8 m");
  if (!(node_grade_limit >= 0 && node_grade_limit <= profile.max_grade))
    return bad("node_grade_limit must be in [0, max_grade]");
  if (!(terrain_wavelength_m > 100.0)) return bad("terrain wavelength must be > 100 m");
  if (!std::isfinite(base_elevation_m) || std::fabs(origin.lat_deg) > 90 || std::fabs(origin.lon_deg) > 180)
    return bad("bad origin or base elevation");
  return Status::Ok();
}

Result<AttitudeMap> synth_network(const NetworkOptions& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"network options: " + st.error()};
  Rng rng(opt.seed);
  const TerrainField terrain(opt.base_elevation_m, opt.terrain_wavelength_m, opt.node_grade_limit, rng);
  MapBuilder b(opt.origin, opt.profile.spacing_m);
  std::vector<Road> roads;
  bool two_way = true;

  if (opt.kind == NetworkKind::Loop) {
    b.add_node(Vec2::Zero());
    roads.push_back({0, 0, oval(opt.loop_length_m), "loop"});
    two_way = opt.loop_two_way;
  } else if (opt.kind == NetworkKind::Grid) {
    const int nc = opt.cols + 1;
    for (int r = 0; r <= opt.rows; ++r)
      for (int c = 0; c < nc; ++c) b.add_node(Vec2(c * opt.block_m, r * opt.block_m));
    auto id = [&](int r, int c) { return static_cast<NodeId>(r * nc + c); };
    auto pos = [&](int r, int c) { return Vec2(c * opt.block_m, r * opt.block_m); };
    for (int r = 0; r <= opt.rows; ++r)
      for (int c = 0; c < opt.cols; ++c)
        roads.push_back({id(r, c), id(r, c + 1), {pos(r, c), pos(r, c + 1)}, fmt::format("row {} block {}", r, c)});
    for (int c = 0; c < nc; ++c)
      for (int r = 0; r < opt.rows; ++r)
        roads.push_back({id(r, c), id(r + 1, c), {pos(r, c), pos(r + 1, c)}, fmt::format("col {} block {}", c, r)});
  } else {
    const double d = opt.random_edge_m;
    // Spanning tree of an m×m lattice ≈ 0.7 of the target road length (two-way).
    const double road_target = 0.5 * opt.random_total_length_m;
    const int m = std::max(2, static_cast<int>(std::ceil(std::sqrt(0.7 * road_target / (1.05 * d) + 1.0))));
    std::vector<Vec2> pos;
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i)
        pos.emplace_back(i * d + rng.uniform(-0.25, 0.25) * d, j * d + rng.uniform(-0.25, 0.25) * d);
    for (const auto& p : pos) b.add_node(p);
    std::vector<std::pair<NodeId, NodeId>> edges;
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const auto n = static_cast<NodeId>(j * m + i);
        if (i + 1 < m) edges.emplace_back(n, n + 1);
        if (j + 1 < m) edges.emplace_back(n, static_cast<NodeId>(n + m));
      }
    shuffle(edges, rng);
    UnionFind uf(pos.size());
    std::vector<std::pair<NodeId, NodeId>> extra;
    double total = 0.0;
    for (const auto& [a, c] : edges) {
      if (uf.unite(a, c)) {
        roads.push_back({a, c, curved(pos[a], pos[c], rng), ""});
        total += 2.0 * poly_length(roads.back().poly);
      } else {
        extra.emplace_back(a, c);
      }
    }
    for (const auto& [a, c] : extra) {
      if (total >= opt.random_total_length_m) break;
      roads.push_back({a, c, curved(pos[a], pos[c], rng), ""});
      total += 2.0 * poly_length(roads.back().poly);
    }
    for (std::size_t i = 0; i < roads.size(); ++i) roads[i].name = fmt::format("street {}", i);
  }

  double total = 0.0;
  for (const auto& r : roads) total += poly_length(r.poly) * (two_way ? 2.0 : 1.0);
  b.reserve_samples(static_cast<std::size_t>(total / opt.profile.spacing_m) + 4 * roads.size(),
                    opt.profile.with_roll);
  for (std::size_t i = 0; i < roads.size(); ++i) {
    const Road& r = roads[i];
    Rng road_rng = Rng::stream(opt.seed, i);
    const bool closed = r.a == r.b;
    RoadProfile rp = synth_road_profile(r.poly, terrain(r.poly.front()), terrain(r.poly.back()), closed,
                                        opt.profile, road_rng);
    SegmentSpec spec{r.a, r.b, r.poly, std::move(rp.pitch_deg), std::move(rp.roll_deg), r.name, rp.length_m, {}};
    auto added = two_way ? b.add_two_way(spec) : b.add_segment(spec);
    if (!added) return Error{added.error()};
  }
  return b.build();
}

NetworkOptions default_map_options() {
  NetworkOptions o;
  o.kind = NetworkKind::Grid;
  o.rows = 3;
  o.cols = 3;
  o.block_m = 300.0;
  o.profile.roughness.road_class = RoughnessClass::B;
  o.profile.spacing_m = 0.5;
  o.profile.wheelbase_m = 2.7;
  o.profile.with_roll = true;
  o.seed = 1;
  return o;
}

AttitudeMap default_map() {
  auto m = synth_network(default_map_options());
  // The options are fixed and valid; a failure here is a programming error.
  if (!m) throw std::logic_error("default_map: " + m.error());
  return std::move(m).value();
}

}  // namespace terraloc
