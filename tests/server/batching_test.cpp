// Fleet batches without DDS: a batch's samples are checked one by one (a bad
// one is rejected alone), answers keep their source, the per-thread answer
// batches, the client's pending batch, and the option checks.
#include "wire/batching.hpp"
#include "wire/endpoints.hpp"
#include "session/session_manager.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <thread>

#include "map/synth_network.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::service {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

/// One vehicle's known-start open and `n` noise-free samples of its drive.
struct Drive1 {
  ControlMsg open;
  std::vector<SampleMsg> samples;
};
Drive1 drive(const std::string& id, std::uint64_t seed, std::size_t n) {
  DriveOptions d;
  d.duration_s = static_cast<double>(n) / d.rate_hz + 0.1;
  auto dr = simulate_drive(test_map(), d, seed);
  EXPECT_TRUE(dr.ok());
  Drive1 out;
  out.open.vehicle_id = id;
  out.open.sensor_profile = "HG1700";
  out.open.t0_s = dr->samples.front().t_s - 0.01;
  out.open.hint = PositionHint{dr->samples.front().segment, dr->samples.front().s_m, 2.0,
                               dr->samples.front().v_mps, 1.0};
  for (std::size_t k = 0; k < n; ++k) {
    SampleMsg m;
    m.vehicle_id = id;
    m.seq = k;
    m.t_s = dr->samples[k].t_s;
    m.pitch_deg = dr->samples[k].pitch_deg;
    out.samples.push_back(m);
  }
  return out;
}

struct Answers {
  std::mutex mu;
  std::vector<EstimateMsg> all;
  std::vector<EstimateMsg> of(const std::string& id) {
    std::lock_guard l(mu);
    std::vector<EstimateMsg> r;
    for (const auto& e : all)
      if (e.vehicle_id == id && e.kind == EstimateKind::kAnswer) r.push_back(e);
    return r;
  }
};

/// Runs the fleet through a manager: per round one batch of every vehicle's
/// sample (tagged `source`), as the server transport hands a take over.
std::vector<std::vector<EstimateMsg>> run(const std::vector<Drive1>& fleet, std::uint32_t source,
                                          std::size_t* rejected_total = nullptr) {
  Answers out;
  SessionManagerOptions o;
  o.workers = 2;
  o.inactivity_timeout_s = 0;
  {
    SessionManager mgr(test_map(), SensorCatalog::builtin(), o, [&](const EstimateMsg& e) {
      std::lock_guard l(out.mu);
      out.all.push_back(e);
    });
    for (const auto& v : fleet) EXPECT_TRUE(mgr.submit(v.open));
    for (std::size_t k = 0; k < fleet.front().samples.size(); ++k) {
      std::vector<SampleMsg> batch;
      for (const auto& v : fleet) {
        batch.push_back(v.samples[k]);
        batch.back().source = source;
      }
      EXPECT_EQ(mgr.submit(batch), fleet.size());
    }
    mgr.drain_and_stop();
    if (rejected_total) *rejected_total = mgr.summary().samples.rejected_total();
  }
  std::vector<std::vector<EstimateMsg>> per_vehicle;
  for (const auto& v : fleet) per_vehicle.push_back(out.of(v.open.vehicle_id));
  return per_vehicle;
}

TEST(FleetBatch, OneBadSampleIsRejectedAloneAndTheOthersAreAnsweredAsWithoutIt) {
  std::vector<Drive1> fleet;
  for (int i = 0; i < 4; ++i) fleet.push_back(drive("batch-veh-" + std::to_string(i), 40 + i, 100));
  const auto clean = run(fleet, kNoBatchSource);
  std::vector<Drive1> spoiled = fleet;
  spoiled[2].samples[50].pitch_deg = NAN;  // one vehicle's sample inside the round-50 batch
  std::size_t rejected = 0;
  const auto got = run(spoiled, 7, &rejected);
  EXPECT_EQ(rejected, 1u);
  for (std::size_t i = 0; i < fleet.size(); ++i) {
    ASSERT_EQ(got[i].size(), 100u) << "vehicle " << i;
    for (std::size_t k = 0; k < 100; ++k) {
      const EstimateMsg& e = got[i][k];
      EXPECT_EQ(e.seq, k);
      EXPECT_EQ(e.source, 7u) << "answers go back to the batch's source";
      if (i == 2 && k == 50) {
        EXPECT_EQ(e.reason, wire_code(RejectReason::kNonFinitePitch));
        EXPECT_EQ(e.verdict, static_cast<std::uint8_t>(SampleVerdict::kRejectedInput));
        continue;
      }
      EXPECT_EQ(e.reason, 0u) << "vehicle " << i << " seq " << k;
      if (i != 2) {  // the other vehicles of the batch: exactly as without the bad sample
        EXPECT_EQ(e.segment, clean[i][k].segment);
        EXPECT_EQ(e.s_m, clean[i][k].s_m);
        EXPECT_EQ(e.sigma_s_m, clean[i][k].sigma_s_m);
      }
    }
  }
  // The vehicle with the bad sample went on tracking from its next sample.
  EXPECT_EQ(got[2][51].verdict, static_cast<std::uint8_t>(SampleVerdict::kAccepted));
}

TEST(FleetBatch, SourceTableKeepsZeroForThePerVehicleTopic) {
  SourceTable t;
  EXPECT_EQ(t.name(kNoBatchSource), "");
  const std::uint32_t a = t.intern("gateway-a"), b = t.intern("gateway-b");
  EXPECT_NE(a, kNoBatchSource);
  EXPECT_NE(a, b);
  EXPECT_EQ(t.intern("gateway-a"), a);
  EXPECT_EQ(t.name(a), "gateway-a");
  EXPECT_EQ(t.name(b), "gateway-b");
  EXPECT_EQ(t.name(99), "");
}

EstimateMsg answer(std::uint32_t source, std::uint64_t seq) {
  EstimateMsg e;
  e.vehicle_id = "v" + std::to_string(seq % 7);
  e.seq = seq;
  e.source = source;
  return e;
}

TEST(FleetBatch, EachThreadWritesOneBatchPerSourcePerFlushAndFullBatchesAtOnce) {
  std::mutex mu;
  std::vector<std::pair<std::uint32_t, std::vector<EstimateMsg>>> written;
  EstimateBatcher b([&](std::uint32_t source, const std::vector<EstimateMsg>& v) {
    std::lock_guard l(mu);
    written.emplace_back(source, v);
    return true;
  });
  auto worker = [&](std::uint64_t base) {
    for (std::uint64_t k = 0; k < 10; ++k) {
      EXPECT_TRUE(b.append(answer(1, base + k)));
      EXPECT_TRUE(b.append(answer(2, base + k)));
    }
    EXPECT_TRUE(b.flush());
    EXPECT_TRUE(b.flush());  // nothing pending: nothing written
  };
  std::thread t1(worker, 0), t2(worker, 1000);
  t1.join();
  t2.join();
  ASSERT_EQ(written.size(), 4u);  // 2 threads x 2 sources
  for (const auto& [source, v] : written) {
    ASSERT_EQ(v.size(), 10u);
    const std::uint64_t base = v.front().seq;  // one thread's answers only, in order
    for (std::size_t k = 0; k < v.size(); ++k) {
      EXPECT_EQ(v[k].seq, base + k);
      EXPECT_EQ(v[k].source, source);
    }
  }
  written.clear();
  for (std::uint64_t k = 0; k < kBatchWriteSamples + 5; ++k) EXPECT_TRUE(b.append(answer(3, k)));
  ASSERT_EQ(written.size(), 1u);
  EXPECT_EQ(written[0].second.size(), kBatchWriteSamples);
  EXPECT_TRUE(b.flush());
  ASSERT_EQ(written.size(), 2u);
  EXPECT_EQ(written[1].second.size(), 5u);
  EstimateBatcher failing([](std::uint32_t, const std::vector<EstimateMsg>&) { return false; });
  EXPECT_TRUE(failing.append(answer(1, 0)));
  EXPECT_FALSE(failing.flush());
}

TEST(FleetBatch, ClientBatchLeavesOnFlushOrWhenFullInPublishOrder) {
  std::vector<std::vector<SampleMsg>> written;
  AttitudeBatcher b(1, [&](std::uint32_t region, const std::vector<SampleMsg>& v) {
    EXPECT_EQ(region, 0u);
    written.push_back(v);
    return true;
  });
  SampleMsg m;
  m.vehicle_id = "veh";
  for (std::uint64_t k = 0; k < 3; ++k) {
    m.seq = k;
    EXPECT_TRUE(b.append(0, m));
  }
  EXPECT_TRUE(written.empty());
  EXPECT_TRUE(b.flush());
  ASSERT_EQ(written.size(), 1u);
  ASSERT_EQ(written[0].size(), 3u);
  EXPECT_EQ(written[0][2].seq, 2u);
  EXPECT_TRUE(b.flush());
  EXPECT_EQ(written.size(), 1u);  // empty batches are not written
  for (std::uint64_t k = 0; k < kBatchWriteSamples; ++k) EXPECT_TRUE(b.append(0, m));
  EXPECT_EQ(written.size(), 2u);
  EXPECT_EQ(written[1].size(), kBatchWriteSamples);
  EXPECT_FALSE(b.append(1, m)) << "no such region";
}

TEST(FleetBatch, TransportOptionsRefuseBatchWithSecurityOrWithoutSource) {
  TransportOptions o;
  o.batch = true;
  o.role = TransportRole::kClient;
  std::string why;
  why = o.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("batch_source"), std::string::npos) << why;
  o.batch_source = std::string(65, 's');
  EXPECT_FALSE(o.IsValid());
  o.batch_source = "fleet-gateway";
  EXPECT_EQ(o.IsValid().error(), "");
  TransportOptions server = o;
  server.role = TransportRole::kServer;
  server.batch_source.clear();
  EXPECT_EQ(server.IsValid().error(), "");
  TransportOptions sharded = server;
  sharded.regions = 2;
  EXPECT_EQ(sharded.IsValid().error(), "");  // batch readers per region partition
  TransportOptions standby = server;
  standby.hot_standby = true;
  EXPECT_EQ(standby.IsValid().error(), "");  // the standby reads the active server's EstimateBatches
  // Six readable files: valid unsecured-or-secured, but not with batch.
  const std::string dir = ::testing::TempDir();
  TransportOptions secured = server;
  std::string* files[] = {&secured.security.identity_ca, &secured.security.identity_certificate,
                          &secured.security.private_key, &secured.security.permissions_ca,
                          &secured.security.governance,  &secured.security.permissions};
  int i = 0;
  for (std::string* f : files) {
    *f = dir + "/batching-test-file-" + std::to_string(i++);
    std::ofstream(*f) << "x";
  }
  why = secured.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("not available with DDS Security"), std::string::npos) << why;
  secured.batch = false;
  EXPECT_EQ(secured.IsValid().error(), "");
  for (std::string* f : files) std::remove(f->c_str());
  TransportOptions depth = server;
  depth.batch_depth = 0;
  why = depth.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("batch_depth"), std::string::npos) << why;
}

}  // namespace
}  // namespace terraloc::service
