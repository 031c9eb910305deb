// Fleet batches through real DDS in one process (loopback): a server-role
// transport of each vendor reads a client transport's AttitudeBatch as
// tagged samples, and ignores, counts and reports malformed batches written
// by a raw Cyclone writer (empty source_id, no samples).
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "wire/endpoints.hpp"
#include "terraloc.h"  // idlc-generated C types (terraloc_idl_cyclone)

namespace terraloc::wire {
namespace {

using Clock = std::chrono::steady_clock;

struct Seen {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<SampleMsg> samples;
  std::vector<std::string> errors;
  template <typename Pred>
  bool wait(Pred p, std::chrono::seconds t = std::chrono::seconds(10)) {
    std::unique_lock l(mu);
    return cv.wait_for(l, t, p);
  }
};

/// A plain Cyclone writer of terraloc_attitude_batch, for batches the client library never writes.
class RawBatchWriter {
 public:
  explicit RawBatchWriter(std::uint32_t domain) {
    pp_ = dds_create_participant(domain, nullptr, nullptr);
    dds_qos_t* q = dds_create_qos();
    dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(q, 1, &xcdr1);
    topic_ = dds_create_topic(pp_, &terraloc_AttitudeBatch_desc, kAttitudeBatchTopic, q, nullptr);
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 100);
    writer_ = dds_create_writer(pp_, topic_, q, nullptr);
    dds_delete_qos(q);
  }
  ~RawBatchWriter() {
    if (pp_ > 0) dds_delete(pp_);
  }
  bool ok() const { return pp_ > 0 && topic_ > 0 && writer_ > 0; }
  bool matched() const {
    dds_publication_matched_status_t st;
    return dds_get_publication_matched_status(writer_, &st) == DDS_RETCODE_OK && st.current_count > 0;
  }
  bool write(const char* source, std::uint32_t n) {
    std::vector<terraloc_AttitudeSample> items(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      terraloc_AttitudeSample& s = items[i];
      s = terraloc_AttitudeSample{};
      std::snprintf(s.vehicle_id, sizeof s.vehicle_id, "raw-%u", i);
      s.t_s = 1.0;
    }
    terraloc_AttitudeBatch b{};
    std::snprintf(b.source_id, sizeof b.source_id, "%s", source);
    b.batch_seq = 42;
    b.samples._length = b.samples._maximum = n;
    b.samples._buffer = n ? items.data() : nullptr;
    b.samples._release = false;
    return dds_write(writer_, &b) == DDS_RETCODE_OK;
  }

 private:
  dds_entity_t pp_ = 0, topic_ = 0, writer_ = 0;
};

class BatchTransport : public ::testing::TestWithParam<DdsVendor> {};

TransportOptions batch_server_options(DdsVendor vendor, std::uint32_t domain) {
  TransportOptions o;
  o.vendor = vendor;
  o.role = TransportRole::kServer;
  o.domain = domain;
  o.batch = true;
  return o;
}

TEST_P(BatchTransport, SplitsBatchesIntoTaggedSamplesAndReportsMalformedOnes) {
  const std::uint32_t domain = GetParam() == DdsVendor::kCyclone ? 224 : 225;
  Seen seen;
  const TransportOptions so = batch_server_options(GetParam(), domain);
  auto server = make_server_endpoint(so);
  server->set_sample_handler([&](std::vector<SampleMsg>& b) {
    std::lock_guard l(seen.mu);
    seen.samples.insert(seen.samples.end(), b.begin(), b.end());
    seen.cv.notify_all();
  });
  server->set_batch_error_handler([&](const std::string& what) {
    std::lock_guard l(seen.mu);
    seen.errors.push_back(what);
    seen.cv.notify_all();
  });
  const Status server_started = server->start();
  ASSERT_TRUE(server_started) << server_started.error();

  TransportOptions co = so;
  co.role = TransportRole::kClient;
  co.vendor = DdsVendor::kCyclone;
  co.batch_source = "batch-transport-test";
  auto client = make_vehicle_endpoint(co);
  const Status client_started = client->start();
  ASSERT_TRUE(client_started) << client_started.error();
  RawBatchWriter raw(domain);
  ASSERT_TRUE(raw.ok());
  // Both writers matched to the server's reader before writing (volatile).
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while ((!client->all_matched() || !raw.matched()) && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(client->all_matched());
  ASSERT_TRUE(raw.matched());

  // A good batch of three vehicles through the client transport.
  for (int i = 0; i < 3; ++i) {
    SampleMsg m;
    m.vehicle_id = "good-" + std::to_string(i);
    m.seq = 7;
    m.t_s = 2.5;
    ASSERT_TRUE(client->publish(m));
  }
  client->flush();
  ASSERT_TRUE(seen.wait([&] { return seen.samples.size() >= 3; })) << "the good batch did not arrive";
  // Two malformed ones.
  ASSERT_TRUE(raw.write("", 2));
  ASSERT_TRUE(raw.write("raw-source", 0));
  ASSERT_TRUE(seen.wait([&] { return seen.errors.size() >= 2; })) << "malformed batches not reported";
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::lock_guard l(seen.mu);
  ASSERT_EQ(seen.samples.size(), 3u) << "samples of a malformed batch were queued";
  for (const SampleMsg& m : seen.samples) {
    EXPECT_NE(m.source, kNoBatchSource);
    EXPECT_EQ(m.source, seen.samples.front().source);
    EXPECT_EQ(m.seq, 7u);
    EXPECT_EQ(m.vehicle_id.rfind("good-", 0), 0u);
  }
  EXPECT_NE(seen.errors[0].find("empty source_id"), std::string::npos) << seen.errors[0];
  EXPECT_NE(seen.errors[1].find("no samples"), std::string::npos) << seen.errors[1];
  EXPECT_NE(seen.errors[1].find("raw-source"), std::string::npos) << seen.errors[1];
  const BatchStats st = server->batch_stats();
  EXPECT_EQ(st.batches_malformed, 2u);
  EXPECT_EQ(st.batches_in, 1u);
  EXPECT_EQ(st.batch_samples_in, 3u);
  EXPECT_EQ(client->batch_stats().batches_out, 1u);
  client->stop();
  server->stop();
}

/// 1034 answers for one source leave as batches of kBatchWriteSamples and all
/// reach a client of the other vendor.
TEST_P(BatchTransport, ManyAnswersReachAClientOfTheOtherVendorInBatches) {
  const std::uint32_t domain = GetParam() == DdsVendor::kCyclone ? 224 : 225;
  const DdsVendor other = GetParam() == DdsVendor::kCyclone ? DdsVendor::kFastDds : DdsVendor::kCyclone;
  Seen seen;
  std::vector<EstimateMsg> got;
  const TransportOptions so = batch_server_options(GetParam(), domain);
  auto server = make_server_endpoint(so);
  std::uint32_t source = kNoBatchSource;
  server->set_sample_handler([&](std::vector<SampleMsg>& b) {
    std::lock_guard l(seen.mu);
    source = b.front().source;
    seen.cv.notify_all();
  });
  const Status server_started = server->start();
  ASSERT_TRUE(server_started) << server_started.error();
  TransportOptions co = so;
  co.role = TransportRole::kClient;
  co.vendor = other;
  co.batch_source = "full-batch-test";
  auto client = make_vehicle_endpoint(co);
  client->set_estimate_handler([&](std::vector<EstimateMsg>& b) {
    std::lock_guard l(seen.mu);
    got.insert(got.end(), b.begin(), b.end());
    seen.cv.notify_all();
  });
  const Status client_started = client->start();
  ASSERT_TRUE(client_started) << client_started.error();
  ASSERT_TRUE(client->wait_matched(std::chrono::seconds(10)));
  SampleMsg m;
  m.vehicle_id = "full-0";
  // Matched is not yet delivered across vendors on a busy machine (seen once
  // under ASan): re-send the first batch until the server has seen it.
  bool have_source = false;
  for (int i = 0; i < 30 && !have_source; ++i) {
    ASSERT_TRUE(client->publish(m));
    client->flush();
    have_source = seen.wait([&] { return source != kNoBatchSource; }, std::chrono::seconds(1));
  }
  ASSERT_TRUE(have_source);
  for (std::uint64_t k = 0; k < kMaxBatchSamples + 10; ++k) {
    EstimateMsg e;
    e.vehicle_id = "full-vehicle-" + std::to_string(k % 100);
    e.seq = k;
    e.source = source;
    ASSERT_TRUE(server->publish(e));  // the 1024th writes the full batch
  }
  server->flush();
  EXPECT_TRUE(seen.wait([&] { return got.size() >= kMaxBatchSamples + 10; }))
      << got.size() << " of " << kMaxBatchSamples + 10 << " answers arrived";
  // A batch queued for its route is written and then counted on the
  // transport's thread: its answers can arrive before the count moves.
  const std::uint64_t want_batches = (kMaxBatchSamples + 10 + kBatchWriteSamples - 1) / kBatchWriteSamples;
  const auto counted_by = Clock::now() + std::chrono::seconds(10);
  while (server->batch_stats().batches_out < want_batches && Clock::now() < counted_by)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server->batch_stats().batches_out, want_batches);
  client->stop();
  server->stop();
}

INSTANTIATE_TEST_SUITE_P(Vendors, BatchTransport, ::testing::Values(DdsVendor::kCyclone, DdsVendor::kFastDds),
                         [](const ::testing::TestParamInfo<DdsVendor>& p) { return std::string(to_string(p.param)); });

}  // namespace
}  // namespace terraloc::wire
