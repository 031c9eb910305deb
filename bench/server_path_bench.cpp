// Benchmark of the server's per-sample path without DDS: SampleMsg →
// SessionManager (shard queue, worker) → VehicleSession → TerrainTracker →
// estimate sink, for a fleet of open sessions. The IDL decode step is not
// included: the generated IDL types are private to terraloc_wire.
#include <benchmark/benchmark.h>

#include <malloc.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/session_manager.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

using service::ControlKind;
using service::ControlMsg;
using service::EstimateKind;
using service::EstimateMsg;
using service::SampleMsg;

const AttitudeMap& bench_map() {
  static const AttitudeMap m = default_map();
  return m;
}

/// One realistic 300 s drive (tactical sensor) replayed by every vehicle.
struct Replay {
  Drive drive;
  std::vector<double> pitch;
};
const Replay& bench_replay() {
  static const Replay r = [] {
    Replay out;
    auto road = perturbed_map(bench_map(), PerturbOptions{}, 11);
    DriveOptions d;
    d.duration_s = 300;
    out.drive = std::move(simulate_drive(*road, d, 12)).value();
    AttitudeSensorOptions so;
    so.gyro = SensorCatalog::builtin().find("HG1700")->gyro;
    AttitudeSensor s(so, 0.01, 13);
    for (const auto& t : out.drive.samples) out.pitch.push_back(s.measure(t.pitch_deg, t.pitch_rate_dps));
    return out;
  }();
  return r;
}

void wait_for(const std::atomic<std::size_t>& counter, std::size_t n) {
  while (counter.load(std::memory_order_acquire) < n) std::this_thread::yield();
}

/// range(0) vehicles, range(1) workers; one iteration = one sample of every vehicle, all answered.
void BM_ServerPath(benchmark::State& state) {
  const auto vehicles = static_cast<std::size_t>(state.range(0));
  const Replay& rp = bench_replay();
  std::atomic<std::size_t> answers{0}, events{0};
  service::SessionManagerOptions o;
  o.workers = static_cast<std::size_t>(state.range(1));
  o.inactivity_timeout_s = 0;
  service::SessionManager mgr(bench_map(), SensorCatalog::builtin(), o, [&](const EstimateMsg& e) {
    benchmark::DoNotOptimize(e.s_m);
    if (e.kind == EstimateKind::kAnswer)
      answers.fetch_add(1, std::memory_order_release);
    else
      events.fetch_add(1, std::memory_order_release);
  });
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < vehicles; ++i) ids.push_back("bench-vehicle-" + std::to_string(i));
  const auto& t0 = rp.drive.samples.front();
  auto open_all = [&] {
    const std::size_t e0 = events.load();
    for (const auto& id : ids) {
      ControlMsg m;
      m.vehicle_id = id;
      m.kind = ControlKind::kOpen;
      m.sensor_profile = "HG1700";
      m.t0_s = t0.t_s - 0.01;
      m.hint = service::PositionHint{t0.segment, t0.s_m, 1.0, t0.v_mps, 0.5};
      mgr.submit(std::move(m));
    }
    wait_for(events, e0 + vehicles);
  };
  open_all();
  std::size_t k = 0, expected = 0;
  for (auto _ : state) {
    if (k == rp.pitch.size()) {
      state.PauseTiming();
      open_all();  // re-opening restarts each session at the drive's start
      k = 0;
      state.ResumeTiming();
    }
    for (const auto& id : ids) {
      SampleMsg m;
      m.vehicle_id = id;
      m.seq = k;
      m.t_s = rp.drive.samples[k].t_s;
      m.pitch_deg = rp.pitch[k];
      mgr.submit(std::move(m));
    }
    expected += vehicles;
    wait_for(answers, expected);
    ++k;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(expected));
  state.SetLabel("items = answered samples");
  mgr.drain_and_stop();
}
BENCHMARK(BM_ServerPath)
    ->Args({1, 1})
    ->Args({100, 1})
    ->Args({100, 2})
    ->Args({1000, 2})
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

/// Heap held per idle session (known start, no samples yet): malloc'd bytes
/// in use (mallinfo2) before and after opening range(0) sessions, divided by
/// the count. Excludes DDS (instances in readers/writers) — see
/// docs/PERFORMANCE.md for the whole-process RSS per session.
void BM_IdleSessionHeap(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const Replay& rp = bench_replay();
  const auto& t0 = rp.drive.samples.front();
  double per_session = 0.0;
  mallopt(M_ARENA_MAX, 1);  // worker threads allocate in the main arena: mallinfo2 sees it all
  for (auto _ : state) {
    std::atomic<std::size_t> events{0};
    service::SessionManagerOptions o;
    o.workers = 2;
    o.inactivity_timeout_s = 0;
    auto mgr = std::make_unique<service::SessionManager>(bench_map(), SensorCatalog::builtin(), o,
                                                         [&](const EstimateMsg&) { events.fetch_add(1); });
    malloc_trim(0);
    const std::size_t before = mallinfo2().uordblks;
    for (std::size_t i = 0; i < n; ++i) {
      ControlMsg m;
      m.vehicle_id = "idle-vehicle-" + std::to_string(i);
      m.kind = ControlKind::kOpen;
      m.sensor_profile = "HG1700";
      m.t0_s = t0.t_s - 0.01;
      m.hint = service::PositionHint{t0.segment, t0.s_m, 1.0, t0.v_mps, 0.5};
      mgr->submit(std::move(m));
    }
    wait_for(events, n);
    const std::size_t after = mallinfo2().uordblks;
    per_session = (static_cast<double>(after) - static_cast<double>(before)) / static_cast<double>(n);
    state.PauseTiming();
    mgr->drain_and_stop();
    mgr.reset();
    state.ResumeTiming();
  }
  state.counters["heap_bytes_per_session"] = per_session;
}
BENCHMARK(BM_IdleSessionHeap)->Arg(10000)->Iterations(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace terraloc

BENCHMARK_MAIN();
