// Cost of checkpoints and of recovery for N tracking sessions: snapshot on
// the worker, encoding, one state-database transaction (first insert and a
// steady-state update of every row), file size per session, and the restart
// path (read + decode + restore every session). Results: docs/PERFORMANCE.md.
#include <time.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "session/session_snapshot.hpp"
#include "session/vehicle_session.hpp"
#include "state/state_store.hpp"
#include "track/drive_sim.hpp"

namespace {

using namespace terraloc;
using namespace terraloc::service;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// CPU time of this thread [s]: the machine may be shared, wall time then overstates the cost.
double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::size_t> counts = {1000, 10000};
  std::string synchronous = "normal", dir = std::filesystem::temp_directory_path().string();
  std::size_t samples = 200;
  CLI::App app{"terraloc state-database benchmark: checkpoint and recovery cost for N sessions"};
  app.add_option("--sessions", counts, "Session counts to measure")->capture_default_str();
  app.add_option("--synchronous", synchronous, "normal|full (PRAGMA synchronous)")->capture_default_str();
  app.add_option("--samples", samples, "Samples each session tracks before the snapshot")
      ->capture_default_str();
  app.add_option("--dir", dir, "Directory for the database file")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const AttitudeMap map = default_map();
  // A few real drives, shared round-robin: the snapshots carry real state.
  std::vector<Drive> drives;
  for (std::uint64_t s = 1; s <= 16; ++s) {
    DriveOptions d;
    d.duration_s = static_cast<double>(samples) / d.rate_hz + 0.5;
    auto dr = simulate_drive(map, d, s);
    if (!dr) return std::fprintf(stderr, "%s\n", dr.error().c_str()), 1;
    drives.push_back(std::move(dr).value());
  }
  std::printf("wall time, and [thread CPU time] where the work is CPU only\n");
  std::printf("%8s %8s %16s %16s %10s %10s %10s %12s %16s\n", "sessions", "open_s", "snapshot_ms",
              "encode_ms", "insert_ms", "update_ms", "B/session", "file_B/sess", "restore_s");
  for (std::size_t n : counts) {
    std::vector<std::unique_ptr<VehicleSession>> sessions;
    sessions.reserve(n);
    auto t0 = Clock::now();
    const auto now = VehicleSession::Clock::now();
    for (std::size_t i = 0; i < n; ++i) {
      const Drive& dr = drives[i % drives.size()];
      ControlMsg o;
      o.vehicle_id = "bench-vehicle-" + std::to_string(i);
      o.sensor_profile = "HG1700";
      o.t0_s = dr.samples.front().t_s - 0.01;
      o.hint = PositionHint{dr.samples.front().segment, dr.samples.front().s_m, 2.0, dr.samples.front().v_mps,
                            1.0};
      auto v = VehicleSession::open(map, SensorCatalog::builtin(), SessionDefaults{}, o);
      if (!v) return std::fprintf(stderr, "%s\n", v.error().c_str()), 1;
      Rng rng(i);
      for (std::size_t k = 0; k < samples && k < dr.samples.size(); ++k) {
        SampleMsg m;
        m.vehicle_id = o.vehicle_id;
        m.seq = k;
        m.t_s = dr.samples[k].t_s;
        m.pitch_deg = dr.samples[k].pitch_deg + 0.02 * rng.normal();
        (*v)->on_sample(m, now);
      }
      sessions.push_back(std::move(v).value());
    }
    const double open_s = since(t0);

    t0 = Clock::now();
    double c0 = cpu_now();
    std::vector<SessionSnapshot> snaps;
    snaps.reserve(n);
    for (const auto& s : sessions) snaps.push_back(s->snapshot(/*with_guard=*/false));
    const double snap_ms = 1e3 * since(t0), snap_cpu_ms = 1e3 * (cpu_now() - c0);
    t0 = Clock::now();
    c0 = cpu_now();
    std::vector<std::vector<std::uint8_t>> blobs;
    blobs.reserve(n);
    std::size_t bytes = 0;
    for (const auto& s : snaps) {
      blobs.push_back(encode_session_snapshot(s));
      bytes += blobs.back().size();
    }
    const double encode_ms = 1e3 * since(t0), encode_cpu_ms = 1e3 * (cpu_now() - c0);

    const std::string path = dir + "/terraloc-state-bench-" + std::to_string(n) + ".db";
    for (const char* sfx : {"", "-wal", "-shm"}) std::filesystem::remove(path + sfx);
    double insert_ms = 0, update_ms = 0, restore_s = 0, restore_cpu_s = 0;
    std::uintmax_t file_bytes = 0;
    {
      auto st = StateStore::open(path, synchronous);
      if (!st) return std::fprintf(stderr, "%s\n", st.error().c_str()), 1;
      t0 = Clock::now();
      if (auto r = (*st)->write(snaps, blobs, {}); !r)
        return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
      insert_ms = 1e3 * since(t0);
      t0 = Clock::now();
      if (auto r = (*st)->write(snaps, blobs, {}); !r)
        return std::fprintf(stderr, "%s\n", r.error().c_str()), 1;
      update_ms = 1e3 * since(t0);
    }
    file_bytes = std::filesystem::file_size(path);  // closing checkpointed the WAL into the file
    {
      t0 = Clock::now();
      c0 = cpu_now();
      auto st = StateStore::open(path, synchronous);
      if (!st) return std::fprintf(stderr, "%s\n", st.error().c_str()), 1;
      auto loaded = (*st)->load_sessions();
      if (!loaded || loaded->sessions.size() != n) return std::fprintf(stderr, "load failed\n"), 1;
      std::size_t ok = 0;
      for (const auto& s : loaded->sessions) ok += VehicleSession::restore(map, s).ok();
      restore_s = since(t0);
      restore_cpu_s = cpu_now() - c0;
      if (ok != n) return std::fprintf(stderr, "%zu of %zu restored\n", ok, n), 1;
    }
    std::printf("%8zu %8.2f %7.1f [%6.1f] %7.1f [%6.1f] %10.1f %10.1f %10zu %12ju %6.2f [%6.2f]\n", n, open_s,
                snap_ms, snap_cpu_ms, encode_ms, encode_cpu_ms, insert_ms, update_ms, bytes / n,
                file_bytes / n, restore_s, restore_cpu_s);
    for (const char* sfx : {"", "-wal", "-shm"}) std::filesystem::remove(path + sfx);
  }
  return 0;
}
