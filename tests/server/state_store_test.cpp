// The state database and checkpoints without DDS: session snapshots round
// trip and resume exactly, the manager hands changed/ended sessions to its
// checkpoint sink and adopts restored ones, the store writes and reads rows,
// and refuses (naming the file and problem) corrupt, foreign and locked files.
#include "state/state_store.hpp"

#include <gtest/gtest.h>

#include <sqlite3.h>
#include <unistd.h>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "session/session_manager.hpp"
#include "state/checkpointer.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::service {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

struct Fleet {
  std::vector<ControlMsg> opens;
  std::vector<std::vector<SampleMsg>> samples;
};

Fleet make_fleet(std::size_t n, std::size_t samples) {
  Fleet f;
  for (std::size_t i = 0; i < n; ++i) {
    DriveOptions d;
    d.duration_s = static_cast<double>(samples) / d.rate_hz + 0.1;
    auto dr = simulate_drive(test_map(), d, 50 + i);
    EXPECT_TRUE(dr.ok());
    const std::string id = "state-test-vehicle-" + std::to_string(i);
    ControlMsg o;
    o.vehicle_id = id;
    o.sensor_profile = "HG1700";
    o.t0_s = dr->samples.front().t_s - 0.01;
    o.hint = PositionHint{dr->samples.front().segment, dr->samples.front().s_m, 2.0,
                          dr->samples.front().v_mps, 1.0};
    f.opens.push_back(o);
    Rng rng(i + 7);
    std::vector<SampleMsg> v;
    for (std::size_t k = 0; k < samples; ++k) {
      const TruthSample& t = dr->samples[k];
      SampleMsg m;
      m.vehicle_id = id;
      m.seq = k;
      m.t_s = t.t_s;
      m.pitch_deg = t.pitch_deg + 0.02 * rng.normal();
      v.push_back(m);
    }
    f.samples.push_back(std::move(v));
  }
  return f;
}

std::string temp_path(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("terraloc-state-test-" + std::to_string(getpid()) + "-" + name);
  for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(p.string() + s);
  return p.string();
}

TEST(SessionSnapshot, RoundTripResumesTheSessionExactly) {
  const Fleet f = make_fleet(1, 1500);
  auto a = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, f.opens[0]);
  ASSERT_TRUE(a.ok()) << a.error();
  // Arrivals at the sample rate (the session rate-limits by arrival time).
  const auto t0 = VehicleSession::Clock::now();
  auto now = [&](std::size_t k) { return t0 + std::chrono::milliseconds(10 * k); };
  for (std::size_t k = 0; k < 700; ++k) (*a)->on_sample(f.samples[0][k], now(k));
  ASSERT_TRUE((*a)->set_estimate_rate(5.0).ok());
  const auto bytes = encode_session_snapshot((*a)->snapshot());
  auto snap = decode_session_snapshot(bytes.data(), bytes.size());
  ASSERT_TRUE(snap.ok()) << snap.error();
  EXPECT_EQ(snap->last_seq, 699u);
  EXPECT_EQ(snap->open.vehicle_id, f.opens[0].vehicle_id);
  auto b = VehicleSession::restore(test_map(), *snap);
  ASSERT_TRUE(b.ok()) << b.error();
  EXPECT_EQ((*b)->counters().samples, 700u);
  for (std::size_t k = 700; k < 1500; ++k) {
    const EstimateMsg ea = (*a)->on_sample(f.samples[0][k], now(k));
    const EstimateMsg eb = (*b)->on_sample(f.samples[0][k], now(k));
    ASSERT_EQ(ea.s_m, eb.s_m) << k;
    ASSERT_EQ(ea.v_mps, eb.v_mps) << k;
    ASSERT_EQ(ea.segment, eb.segment) << k;
    ASSERT_EQ((*a)->should_publish(ea.t_s), (*b)->should_publish(eb.t_s)) << k;
  }
  EXPECT_EQ((*a)->counters().accepted, (*b)->counters().accepted);
}

TEST(SessionSnapshot, DamageIsNamed) {
  const Fleet f = make_fleet(1, 50);
  auto a = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, f.opens[0]);
  ASSERT_TRUE(a.ok());
  auto bytes = encode_session_snapshot((*a)->snapshot());
  for (std::size_t n : {std::size_t{0}, std::size_t{10}, bytes.size() / 2, bytes.size() - 1}) {
    auto r = decode_session_snapshot(bytes.data(), n);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().find("session snapshot"), std::string::npos) << r.error();
  }
  bytes[40] ^= 1;
  auto r = decode_session_snapshot(bytes.data(), bytes.size());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("CRC-32"), std::string::npos) << r.error();
}

/// Collects checkpoint batches from the worker threads.
struct Batches {
  std::mutex mu;
  std::condition_variable cv;
  std::map<std::string, SessionSnapshot> latest;
  std::vector<std::string> ended;
  void operator()(CheckpointBatch&& b) {
    std::lock_guard l(mu);
    for (auto& s : b.changed) latest[s.open.vehicle_id] = std::move(s);
    for (auto& id : b.ended) {
      latest.erase(id);
      ended.push_back(id);
    }
    cv.notify_all();
  }
};

TEST(SessionManagerCheckpoint, SinkGetsChangedAndEndedSessionsAndAdoptRestores) {
  const Fleet f = make_fleet(6, 300);
  std::map<std::string, SessionSnapshot> saved;
  {
    SessionManagerOptions o;
    o.workers = 2;
    o.inactivity_timeout_s = 0;
    o.checkpoint_interval_s = 0.2;
    SessionManager m(test_map(), SensorCatalog::builtin(), o, [](const EstimateMsg&) {});
    Batches b;
    m.set_checkpoint_sink(std::ref(b));
    for (const auto& op : f.opens) ASSERT_TRUE(m.submit(op));
    for (std::size_t k = 0; k < 300; ++k)
      for (const auto& s : f.samples) ASSERT_TRUE(m.submit(s[k]));
    ControlMsg close;
    close.vehicle_id = f.opens[5].vehicle_id;
    close.kind = ControlKind::kClose;
    ASSERT_TRUE(m.submit(close));
    m.drain_and_stop();  // the last batch comes from here
    std::lock_guard l(b.mu);
    ASSERT_EQ(b.latest.size(), 5u);
    EXPECT_EQ(b.ended, std::vector<std::string>{f.opens[5].vehicle_id});
    for (const auto& [id, s] : b.latest) {
      EXPECT_TRUE(s.has_seq);
      EXPECT_EQ(s.last_seq, 299u) << id;
      EXPECT_EQ(s.counters.samples, 300u) << id;
    }
    saved = b.latest;
  }
  // A new manager adopts them: counted as restored, not opened, counters kept.
  SessionManagerOptions o;
  o.workers = 3;
  o.inactivity_timeout_s = 0;
  SessionManager m(test_map(), SensorCatalog::builtin(), o, [](const EstimateMsg&) {});
  for (const auto& [id, s] : saved) {
    auto v = VehicleSession::restore(test_map(), s);
    ASSERT_TRUE(v.ok()) << v.error();
    ASSERT_TRUE(m.adopt(std::move(v).value()));
  }
  SampleMsg next = f.samples[0].back();
  next.seq = 300;
  next.t_s += 0.01;
  ASSERT_TRUE(m.submit(next));
  m.drain_and_stop();
  const SessionManagerSummary sum = m.summary();
  EXPECT_EQ(sum.sessions_restored, 5u);
  EXPECT_EQ(sum.sessions_opened, 0u);
  EXPECT_EQ(sum.samples.samples, 5u * 300u + 1u);
}

TEST(StateStore, WritesReadsAndDeletesRows) {
  const std::string path = temp_path("rows.db");
  const Fleet f = make_fleet(3, 100);
  std::vector<SessionSnapshot> snaps;
  for (std::size_t i = 0; i < 3; ++i) {
    auto v = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, f.opens[i]);
    ASSERT_TRUE(v.ok());
    for (const auto& s : f.samples[i]) (*v)->on_sample(s, VehicleSession::Clock::now());
    snaps.push_back((*v)->snapshot());
  }
  {
    auto st = StateStore::open(path, "normal");
    ASSERT_TRUE(st.ok()) << st.error();
    std::vector<std::vector<std::uint8_t>> blobs;
    for (const auto& s : snaps) blobs.push_back(encode_session_snapshot(s));
    ASSERT_TRUE((*st)->write(snaps, blobs, {}).ok());
    ASSERT_TRUE((*st)->write({}, {}, {snaps[1].open.vehicle_id}).ok());
    EXPECT_EQ((*st)->row_count(), 2u);
  }
  auto st = StateStore::open(path, "full");
  ASSERT_TRUE(st.ok()) << st.error();
  auto loaded = (*st)->load_sessions();
  ASSERT_TRUE(loaded.ok()) << loaded.error();
  ASSERT_EQ(loaded->sessions.size(), 2u);
  EXPECT_TRUE(loaded->bad_rows.empty());
  EXPECT_EQ(loaded->sessions[0].open.vehicle_id, snaps[0].open.vehicle_id);
  EXPECT_EQ(loaded->sessions[1].open.vehicle_id, snaps[2].open.vehicle_id);
  EXPECT_EQ(loaded->sessions[1].counters.samples, 100u);
}

TEST(StateStore, CheckpointerWritesMergedBatches) {
  const std::string path = temp_path("ckpt.db");
  const Fleet f = make_fleet(2, 50);
  auto st = StateStore::open(path, "normal");
  ASSERT_TRUE(st.ok()) << st.error();
  {
    Checkpointer c(**st);
    for (std::size_t i = 0; i < 2; ++i) {
      auto v = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, f.opens[i]);
      ASSERT_TRUE(v.ok());
      CheckpointBatch b;
      b.changed.push_back((*v)->snapshot());
      c.submit(std::move(b));
    }
    CheckpointBatch end;
    end.ended.push_back(f.opens[0].vehicle_id);
    c.submit(std::move(end));
    c.stop();
    EXPECT_EQ(c.stats().failures, 0u);
    EXPECT_GE(c.stats().transactions, 1u);
  }
  EXPECT_EQ((*st)->row_count(), 1u);
}

TEST(StateStore, GarbageFileIsRefusedWithItsName) {
  const std::string path = temp_path("garbage.db");
  std::ofstream(path) << std::string(8192, 'x');
  auto st = StateStore::open(path, "normal");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find(path), std::string::npos) << st.error();
  EXPECT_NE(st.error().find("not an SQLite database"), std::string::npos) << st.error();
  // The documented way out: move it aside (never deleted) and start fresh.
  auto moved = move_state_aside(path);
  ASSERT_TRUE(moved.ok()) << moved.error();
  EXPECT_TRUE(std::filesystem::exists(*moved));
  EXPECT_EQ(std::filesystem::file_size(*moved), 8192u);
  EXPECT_TRUE(StateStore::open(path, "normal").ok());
  std::filesystem::remove(*moved);
}

TEST(StateStore, ForeignAndOtherVersionFilesAreRefused) {
  const std::string foreign = temp_path("foreign.db");
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(foreign.c_str(), &db), SQLITE_OK);
    sqlite3_exec(db, "CREATE TABLE t(x)", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  auto st = StateStore::open(foreign, "normal");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("not a terraloc state database"), std::string::npos) << st.error();

  const std::string v2 = temp_path("v2.db");
  ASSERT_TRUE(StateStore::open(v2, "normal").ok());
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(v2.c_str(), &db), SQLITE_OK);
    sqlite3_exec(db, "UPDATE meta SET value='2' WHERE key='schema_version'", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  st = StateStore::open(v2, "normal");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("schema_version '2'"), std::string::npos) << st.error();
}

TEST(StateStore, SecondServerOnTheSameFileIsRefused) {
  const std::string path = temp_path("locked.db");
  auto first = StateStore::open(path, "normal");
  ASSERT_TRUE(first.ok()) << first.error();
  auto second = StateStore::open(path, "normal");
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find("in use"), std::string::npos) << second.error();
}

// --check-config: the checks of open() on an existing file, read-only;
// nothing created, nothing locked, nothing moved.
TEST(StateStore, CheckReportsWhatOpenWouldRefuse) {
  const std::string missing = temp_path("check-missing.db");
  std::filesystem::remove(missing);
  auto m = StateStore::check(missing);
  ASSERT_TRUE(m.ok()) << m.error();
  EXPECT_EQ(m->rfind("new", 0), 0u) << *m;
  EXPECT_FALSE(std::filesystem::exists(missing));  // not created
  const std::string garbage = temp_path("check-garbage.db");
  std::ofstream(garbage) << "SQLite format 3" << std::string(8192, '\x5a');
  auto g = StateStore::check(garbage);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().find(garbage), std::string::npos) << g.error();
  EXPECT_FALSE(StateStore::open(garbage, "normal").ok());  // the start agrees
  auto dir = StateStore::check("/tmp");
  ASSERT_FALSE(dir.ok());
  EXPECT_NE(dir.error().find("not a regular file"), std::string::npos) << dir.error();
  // open() refuses what is not a file before SQLite sees it (a device read as an
  // empty database, a directory as "unable to open"), with the same words.
  for (const char* p : {"/tmp", "/dev/zero", "/dev/null"}) {
    auto o = StateStore::open(p, "normal");
    ASSERT_FALSE(o.ok()) << p;
    EXPECT_NE(o.error().find(kStateNotAFile), std::string::npos) << o.error();
  }
  const std::string good = temp_path("check-good.db");
  std::filesystem::remove(good);
  { ASSERT_TRUE(StateStore::open(good, "normal").ok()); }
  auto ok = StateStore::check(good);
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(*ok, "ok");
  // Held by a running server: in use, as open() says.
  auto held = StateStore::open(good, "normal");
  ASSERT_TRUE(held.ok()) << held.error();
  auto busy = StateStore::check(good);
  ASSERT_FALSE(busy.ok());
  EXPECT_NE(busy.error().find(kStateInUse), std::string::npos) << busy.error();
}

TEST(StateStore, BadRowIsReportedAndTheOthersLoad) {
  const std::string path = temp_path("badrow.db");
  const Fleet f = make_fleet(2, 20);
  {
    auto st = StateStore::open(path, "normal");
    ASSERT_TRUE(st.ok());
    std::vector<SessionSnapshot> snaps;
    std::vector<std::vector<std::uint8_t>> blobs;
    for (std::size_t i = 0; i < 2; ++i) {
      auto v = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, f.opens[i]);
      snaps.push_back((*v)->snapshot());
      blobs.push_back(encode_session_snapshot(snaps.back()));
    }
    blobs[1][30] ^= 0xFF;
    ASSERT_TRUE((*st)->write(snaps, blobs, {}).ok());
  }
  auto st = StateStore::open(path, "normal");
  ASSERT_TRUE(st.ok());
  auto loaded = (*st)->load_sessions();
  ASSERT_TRUE(loaded.ok());
  EXPECT_EQ(loaded->sessions.size(), 1u);
  ASSERT_EQ(loaded->bad_rows.size(), 1u);
  EXPECT_NE(loaded->bad_rows[0].find(f.opens[1].vehicle_id), std::string::npos) << loaded->bad_rows[0];
}

TEST(StateOptions, Validation) {
  StateOptions o;
  std::string why;
  EXPECT_TRUE(o.IsValid());
  o.checkpoint_interval_s = 0;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("checkpoint_interval_s"), std::string::npos);
  o = StateOptions{};
  o.synchronous = "off";
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("synchronous"), std::string::npos);
}

}  // namespace
}  // namespace terraloc::service
