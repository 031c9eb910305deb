// Micro-benchmarks of the science core (common/).
#include <benchmark/benchmark.h>

#include "sensor/gyro_noise.hpp"

namespace terraloc {
namespace {

void BM_GyroNoiseSample(benchmark::State& state) {
  GyroNoise g({0.004, 0.005, 200.0, 0.0, 0.0}, 0.01, 1);
  for (auto _ : state) benchmark::DoNotOptimize(g.next_error());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_GyroNoiseSample);

}  // namespace
}  // namespace terraloc

BENCHMARK_MAIN();
