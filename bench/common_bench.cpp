// Micro-benchmarks of the science core (common/).
#include <benchmark/benchmark.h>

#include <vector>

#include "allan/allan_deviation.hpp"
#include "sensor/gyro_noise.hpp"

namespace terraloc {
namespace {

void BM_GyroNoiseSample(benchmark::State& state) {
  GyroNoise g({0.004, 0.005, 200.0, 0.0, 0.0}, 0.01, 1);
  for (auto _ : state) benchmark::DoNotOptimize(g.next_error());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GyroNoiseSample);

// Overlapping Allan deviation of 10^7 samples (Table 1 noise at 100 Hz),
// octave grid: cumulative angle + every τ + EDF/intervals.
void BM_OverlappingAdev(benchmark::State& state) {
  static const std::vector<double> rate = [] {
    GyroNoise g({0.004, 0.005, 200.0, 0.0, 0.0}, 0.01, 1);
    std::vector<double> r(10'000'000);
    for (auto& x : r) x = g.measure(0.0);
    return r;
  }();
  allan::AllanOptions opt;
  for (auto _ : state) {
    auto c = allan::overlapping_adev(rate, 0.01, opt);
    benchmark::DoNotOptimize(c);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(rate.size()));
}
BENCHMARK(BM_OverlappingAdev)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace terraloc

BENCHMARK_MAIN();
