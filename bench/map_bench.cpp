// Benchmarks of the terrain attitude map: lookups, SQLite load, and a
// 10,000 km network at 0.5 m spacing in memory. Numbers: docs/PERFORMANCE.md.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "map/map_store.hpp"
#include "map/synth_network.hpp"

namespace terraloc {
namespace {

struct Query {
  SegmentId id;
  double s;
};

std::vector<Query> queries(const AttitudeMap& m, std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Query> q(n);
  for (auto& x : q) {
    x.id = static_cast<SegmentId>(rng.next_u64() % m.segment_count());
    x.s = rng.uniform(0.0, m.segment(x.id).length_m);
  }
  return q;
}

/// Peak resident set size of this process [bytes] (VmHWM).
double peak_rss_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return 1024.0 * std::stod(line.substr(6));
  return 0.0;
}

const AttitudeMap& builtin() {
  static const AttitudeMap m = default_map();
  return m;
}

void BM_PitchLookup(benchmark::State& state) {
  const AttitudeMap& m = builtin();
  const auto q = queries(m, 4096, 1);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & 4095];
    benchmark::DoNotOptimize(m.pitch(x.id, x.s));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PitchLookup);

void BM_PitchBoxMean10m(benchmark::State& state) {
  const AttitudeMap& m = builtin();
  const auto q = queries(m, 4096, 2);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & 4095];
    benchmark::DoNotOptimize(m.pitch_box_mean(x.id, x.s, 10.0));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PitchBoxMean10m);

void BM_Xy(benchmark::State& state) {
  const AttitudeMap& m = builtin();
  const auto q = queries(m, 4096, 3);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & 4095];
    benchmark::DoNotOptimize(m.xy(x.id, x.s));
  }
}
BENCHMARK(BM_Xy);

void BM_LatLon(benchmark::State& state) {
  const AttitudeMap& m = builtin();
  const auto q = queries(m, 4096, 4);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & 4095];
    benchmark::DoNotOptimize(m.latlon(x.id, x.s));
  }
}
BENCHMARK(BM_LatLon);

/// SQLite → memory for a random network of range(0) km (directed, with roll).
void BM_MapLoad(benchmark::State& state) {
  NetworkOptions o;
  o.kind = NetworkKind::Random;
  o.random_total_length_m = 1000.0 * static_cast<double>(state.range(0));
  o.profile.with_roll = true;
  const AttitudeMap m = synth_network(o).value();
  const std::string path =
      (std::filesystem::temp_directory_path() / ("terraloc_map_bench_" + std::to_string(::getpid()) + ".db")).string();
  const auto bytes = save_map(m, path).value();
  for (auto _ : state) {
    auto r = load_map(path);
    if (!r) state.SkipWithError(r.error().c_str());
    benchmark::DoNotOptimize(r);
  }
  std::filesystem::remove(path);
  state.counters["km"] = m.total_length_m() / 1000.0;
  state.counters["file_bytes_per_m"] = static_cast<double>(bytes) / m.total_length_m();
  state.counters["mem_bytes_per_m"] = static_cast<double>(m.memory_bytes()) / m.total_length_m();
}
BENCHMARK(BM_MapLoad)->Arg(1000)->Unit(benchmark::kMillisecond)->Iterations(3);

/// Synthesises a 10,000 km (directed) random network at 0.5 m spacing, pitch
/// only (2·10⁷ samples), then measures random pitch lookups over all of it.
std::unique_ptr<AttitudeMap> g_big;
void BM_Synth10000km(benchmark::State& state) {
  NetworkOptions o;
  o.kind = NetworkKind::Random;
  o.random_total_length_m = 1.0e7;
  o.random_edge_m = 500.0;
  o.profile.spacing_m = 0.5;
  o.profile.roughness.components = 64;  // fewer sinusoids: synthesis time, not the map, is the cost
  for (auto _ : state) {
    auto r = synth_network(o);
    if (!r) {
      state.SkipWithError(r.error().c_str());
      return;
    }
    g_big = std::make_unique<AttitudeMap>(std::move(r).value());
  }
  std::size_t samples = 0;
  for (SegmentId i = 0; i < g_big->segment_count(); ++i) samples += g_big->pitch_samples(i).size();
  state.counters["km"] = g_big->total_length_m() / 1000.0;
  state.counters["segments"] = static_cast<double>(g_big->segment_count());
  state.counters["samples"] = static_cast<double>(samples);
  state.counters["memory_MB"] = static_cast<double>(g_big->memory_bytes()) / 1e6;
  state.counters["bytes_per_m"] = static_cast<double>(g_big->memory_bytes()) / g_big->total_length_m();
  state.counters["peak_rss_MB"] = peak_rss_bytes() / 1e6;
}
BENCHMARK(BM_Synth10000km)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_PitchLookup10000km(benchmark::State& state) {
  if (!g_big) {
    state.SkipWithError("run BM_Synth10000km first");
    return;
  }
  const auto q = queries(*g_big, 1 << 20, 5);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & ((1 << 20) - 1)];
    benchmark::DoNotOptimize(g_big->pitch(x.id, x.s));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PitchLookup10000km);

void BM_PitchBoxMean10000km(benchmark::State& state) {
  if (!g_big) {
    state.SkipWithError("run BM_Synth10000km first");
    return;
  }
  const auto q = queries(*g_big, 1 << 20, 6);
  std::size_t i = 0;
  for (auto _ : state) {
    const Query& x = q[i++ & ((1 << 20) - 1)];
    benchmark::DoNotOptimize(g_big->pitch_box_mean(x.id, x.s, 10.0));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PitchBoxMean10000km);

}  // namespace
}  // namespace terraloc

BENCHMARK_MAIN();
