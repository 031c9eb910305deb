// The vendor-neutral body of every endpoint, written once: it creates the
// entities of the topic plan, drains readers in batches and hands them to
// the handlers, splits and joins fleet batches, counts them, and checks
// bounds before writing. A vendor supplies a small hook type V (Cyclone:
// cyclone_endpoints.cpp, Fast DDS: fastdds_endpoints.cpp) with:
//   Reader, Writer (value types; a default-constructed one is "none"),
//   IDL type aliases (AttitudeSample, PositionEstimate, ..., EstimateBatch),
//   explicit V(const TransportOptions&),
//   Status open(), Status create_topic(TopicId),
//   Result<Writer> make_writer(const PlanRow&, const std::string* partition),
//   Result<Reader> make_reader(const PlanRow&, const std::vector<std::string>* partitions),
//   template <class Idl, class F> std::size_t take(Reader, std::size_t max, F&& visit)
//     (visit(const Idl&, bool written_by_this_participant) per valid sample; returns samples taken),
//   template <class Idl, class Msg> bool write(Writer, const Msg&, bool send_now),
//   bool write_batch(Writer, const std::string& source, std::uint64_t seq, const std::vector<SampleMsg>&)
//     and the same for EstimateMsg,
//   bool unregister(Writer estimate_writer, const std::string& vehicle_id),
//   void flush(Writer), bool writer_matched(Writer) const, bool reader_matched(Reader) const,
//   bool wait() (until data or a timeout; true when woken for data), void wake(), void close(),
//   static convert(const Idl&) -> message, static BatchHeader header(const Batch&),
//   static void append(const Batch&, std::vector<Msg>&).
// Internal to the wire layer (not installed).
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/status.hpp"
#include "wire/batching.hpp"
#include "wire/endpoints.hpp"
#include "wire/topic_plan.hpp"

namespace terraloc::wire {

template <typename V>
class EndpointCore {
 public:
  using Reader = typename V::Reader;
  using Writer = typename V::Writer;

  EndpointCore(const TransportOptions& o, Handlers& h) : o_(o), h_(h), v_(o_) {}
  ~EndpointCore() { stop(); }
  EndpointCore(const EndpointCore&) = delete;
  EndpointCore& operator=(const EndpointCore&) = delete;

  Status start() {
    if (Status st = o_.IsValid(); !st) return st;
    if (Status st = v_.open(); !st) return st;
    // Only the role's topics: with DDS Security a participant may create a
    // topic only if its permissions grant it.
    for (TopicId t : topics_for(o_))
      if (Status st = v_.create_topic(t); !st) return st;
    const bool client = o_.role == TransportRole::kClient;
    for (const PlanRow& row : plan_for(o_)) {
      const auto t = static_cast<std::size_t>(row.topic);
      if (row.dir == Direction::kWrite) {
        const std::uint32_t n = !row.per_region ? 1
                                : client        ? std::max<std::uint32_t>(o_.regions, 1)
                                                : o_.regions;
        for (std::uint32_t r = 0; r < n; ++r) {
          const std::string partition =
              row.per_region && o_.regions > 0 ? region_partition(r) : std::string();
          const Result<Writer> made = v_.make_writer(row, partition.empty() ? nullptr : &partition);
          if (!made) return Error{made.error()};
          const Writer w = *made;
          writers_[t].push_back(w);
          if (row.high_rate) high_rate_.push_back(w);
          if (row.must_match) match_writers_.push_back(w);
        }
      } else if (!row.per_region) {
        const Result<Reader> made = v_.make_reader(row, nullptr);
        if (!made) return Error{made.error()};
        const Reader r = *made;
        std::lock_guard l(readers_mu_);
        readers_[t].push_back({r, row.qos.others_only});
        if (row.must_match) match_readers_.push_back(r);
      }
    }
    if (o_.regions > 0 && o_.role == TransportRole::kServer && !o_.subscribe_regions.empty())
      if (Status st = add_regions(o_.subscribe_regions); !st) return st;
    if (o_.batch && o_.role == TransportRole::kServer)
      estimate_batcher_ =
          std::make_unique<EstimateBatcher>([this](std::uint32_t source, const std::vector<EstimateMsg>& v) {
            return write_estimate_batch(source, v);
          });
    if (o_.batch && client)
      attitude_batcher_ = std::make_unique<AttitudeBatcher>(
          writers_of(TopicId::kAttitudeBatch).size(),
          [this](std::uint32_t r, const std::vector<SampleMsg>& v) { return write_attitude_batch(r, v); });
    running_ = true;
    thread_ = std::thread([this] { receive_loop(); });
    return Status::Ok();
  }

  /// Sharded server: readers of the plan's per-region rows in these regions' partitions.
  Status add_regions(const std::vector<std::uint32_t>& regions) {
    if (o_.role != TransportRole::kServer || o_.regions == 0 || regions.empty())
      return Error{"add_regions needs a sharded server transport and at least one region"};
    for (std::uint32_t r : regions)
      if (r >= o_.regions) return Error{"region " + std::to_string(r) + " is not below the region count"};
    // One reader per region, so every sample says which partition it came in
    // (SampleMsg::region): a server drops the samples of regions it no longer serves.
    for (std::uint32_t r : regions) {
      const std::vector<std::string> partitions{region_partition(r)};
      for (const PlanRow& row : plan_for(o_)) {
        if (row.dir != Direction::kRead || !row.per_region) continue;
        const Result<Reader> made = v_.make_reader(row, &partitions);
        if (!made) return Error{made.error()};
        std::lock_guard l(readers_mu_);
        readers_[static_cast<std::size_t>(row.topic)].push_back({*made, row.qos.others_only, r});
      }
    }
    return Status::Ok();
  }

  bool publish(const EstimateMsg& m) {
    const Writer w = writer(TopicId::kEstimate);
    if (w == Writer{} || !fits_bounds(m)) return false;
    if (estimate_batcher_ && m.source != kNoBatchSource && m.kind == EstimateKind::kAnswer)
      return estimate_batcher_->append(m);
    return v_.template write<typename V::PositionEstimate>(w, m, false);
  }
  bool publish(const SessionStatusMsg& m) {
    return write_one<typename V::SessionStatus>(TopicId::kStatus, m);
  }
  bool publish(const CommandMsg& m) { return write_one<typename V::SessionCommand>(TopicId::kCommand, m); }
  bool publish(const CommandAck& m) { return write_one<typename V::CommandAck>(TopicId::kAck, m); }
  bool publish(const HeartbeatMsg& m) {
    return write_one<typename V::ServerHeartbeat>(TopicId::kHeartbeat, m);
  }
  bool publish(const HandOverMsg& m) { return write_one<typename V::SessionHandOver>(TopicId::kHandOver, m); }
  bool publish(const ShardHeartbeatMsg& m) {
    return write_one<typename V::ShardHeartbeat>(TopicId::kShardHeartbeat, m);
  }
  bool publish_to(std::uint32_t region, const SampleMsg& m) {
    const std::size_t i = o_.regions > 0 ? region : 0;
    const Writer w = writer(TopicId::kAttitude, i);
    if (w == Writer{} || !fits_bounds(m)) return false;
    if (attitude_batcher_) return attitude_batcher_->append(static_cast<std::uint32_t>(i), m);
    return v_.template write<typename V::AttitudeSample>(w, m, false);
  }
  bool publish_to(std::uint32_t region, const ControlMsg& m) {
    const Writer w = writer(TopicId::kSession, o_.regions > 0 ? region : 0);
    if (w == Writer{} || !fits_bounds(m)) return false;
    return v_.template write<typename V::SessionControl>(w, m, true);
  }

  bool release(const std::string& vehicle_id) {
    const Writer w = writer(TopicId::kEstimate);
    if (w == Writer{} || vehicle_id.empty() || vehicle_id.size() > kMaxVehicleIdLength) return false;
    return v_.unregister(w, vehicle_id);
  }

  void flush() {
    if (estimate_batcher_) estimate_batcher_->flush();
    if (attitude_batcher_) attitude_batcher_->flush();
    for (const Writer w : high_rate_) v_.flush(w);
  }

  bool all_matched() const {
    for (const Writer w : match_writers_)
      if (!v_.writer_matched(w)) return false;
    for (const Reader r : match_readers_)
      if (!v_.reader_matched(r)) return false;
    return true;
  }

  BatchStats batch_stats() const {
    BatchStats s;
    s.batches_in = c_.batches_in.load(std::memory_order_relaxed);
    s.batch_samples_in = c_.batch_samples_in.load(std::memory_order_relaxed);
    s.batches_out = c_.batches_out.load(std::memory_order_relaxed);
    s.batch_samples_out = c_.batch_samples_out.load(std::memory_order_relaxed);
    s.batches_malformed = c_.batches_malformed.load(std::memory_order_relaxed);
    s.batch_write_failures = c_.batch_write_failures.load(std::memory_order_relaxed);
    return s;
  }

  void stop() {
    if (running_.exchange(false)) {
      v_.wake();
      if (thread_.joinable()) thread_.join();
    }
    v_.close();
    estimate_batcher_.reset();
    attitude_batcher_.reset();
    for (auto& w : writers_) w.clear();
    high_rate_.clear();
    match_writers_.clear();
    match_readers_.clear();
    std::lock_guard l(readers_mu_);
    for (auto& r : readers_) r.clear();
  }

 private:
  struct ReaderEntry {
    Reader reader;
    bool skip_own;  ///< PlanRow::others_only where the vendor cannot ignore local samples itself
    std::uint32_t region = kNoRegionId;  ///< the region partition it reads (sharded server)
  };

  /// The order readers are drained in after a wake-up: session control
  /// first so an open queued with samples is seen before them; a hand-over
  /// before the samples it covers (the receiver buffers either way).
  static constexpr std::array<TopicId, kTopicCount> kDrainOrder = {
      TopicId::kSession,        TopicId::kHandOver,  TopicId::kAttitude, TopicId::kAttitudeBatch,
      TopicId::kShardHeartbeat, TopicId::kHeartbeat, TopicId::kEstimate, TopicId::kEstimateBatch,
      TopicId::kCommand,        TopicId::kStatus,    TopicId::kAck};

  const std::vector<Writer>& writers_of(TopicId t) const { return writers_[static_cast<std::size_t>(t)]; }
  Writer writer(TopicId t, std::size_t i = 0) const {
    const auto& ws = writers_of(t);
    return i < ws.size() ? ws[i] : Writer{};
  }

  template <typename Idl, typename Msg>
  bool write_one(TopicId t, const Msg& m) {
    const Writer w = writer(t);
    if (w == Writer{} || !fits_bounds(m)) return false;
    return v_.template write<Idl>(w, m, true);  // low-rate topics: sent at once
  }

  /// Server: one EstimateBatch of `v` (answers of batch source `source`).
  bool write_estimate_batch(std::uint32_t source, const std::vector<EstimateMsg>& v) {
    const std::string id = sources_.name(source);
    const Writer w = writer(TopicId::kEstimateBatch);
    if (id.empty() || v.empty() || w == Writer{}) return false;
    const std::uint64_t seq = estimate_batch_seq_.fetch_add(1, std::memory_order_relaxed);
    return count_batch_write(v_.write_batch(w, id, seq, v), v.size());
  }

  /// Client: one AttitudeBatch of `v` under this connection's source id.
  bool write_attitude_batch(std::uint32_t region, const std::vector<SampleMsg>& v) {
    const Writer w = writer(TopicId::kAttitudeBatch, region);
    if (w == Writer{}) return false;
    const std::uint64_t seq = attitude_batch_seq_.fetch_add(1, std::memory_order_relaxed);
    return count_batch_write(v_.write_batch(w, o_.batch_source, seq, v), v.size());
  }

  /// Takes everything available from `e` in batches of take_batch.
  template <typename Idl, typename Handler>
  void drain(const ReaderEntry& e, Handler& handler) {
    using Msg = decltype(V::convert(std::declval<const Idl&>()));
    std::vector<Msg> batch;
    for (;;) {
      batch.clear();
      const std::size_t n = v_.template take<Idl>(e.reader, o_.take_batch, [&](const Idl& s, bool own) {
        if (!(e.skip_own && own)) batch.push_back(V::convert(s));
      });
      if constexpr (std::is_same_v<Msg, SampleMsg>)
        for (SampleMsg& m : batch) m.region = e.region;
      if (!batch.empty() && handler) handler(batch);
      if (n < o_.take_batch) break;
    }
  }

  /// Server: every AttitudeBatch available, split into samples tagged with
  /// their source, handed to the sample handler once per take.
  void drain_attitude_batches(const ReaderEntry& e) {
    std::vector<SampleMsg> samples;
    for (;;) {
      samples.clear();
      const std::size_t n =
          v_.template take<typename V::AttitudeBatch>(e.reader, o_.take_batch, [&](const auto& b, bool) {
            const BatchHeader head = V::header(b);
            if (!accept_batch(head)) return;
            const std::uint32_t source = sources_.intern(head.source_id);
            const std::size_t first = samples.size();
            V::append(b, samples);
            for (std::size_t k = first; k < samples.size(); ++k) {
              samples[k].source = source;
              samples[k].region = e.region;
            }
          });
      if (!samples.empty() && h_.samples) h_.samples(samples);
      if (n < o_.take_batch) break;
    }
  }

  /// Client: the EstimateBatches addressed to this connection, as estimates.
  /// Hot-standby server: every other server's EstimateBatch (what it delivered).
  void drain_estimate_batches(const ReaderEntry& e) {
    const bool client = o_.role == TransportRole::kClient;
    std::vector<EstimateMsg> estimates;
    for (;;) {
      estimates.clear();
      const std::size_t n =
          v_.template take<typename V::EstimateBatch>(e.reader, o_.take_batch, [&](const auto& b, bool own) {
            if (e.skip_own && own) return;  // our own answers
            const BatchHeader head = V::header(b);
            if (client && head.source_id != o_.batch_source) return;  // another connection's answers
            if (client) count_batch_in(head.count);
            V::append(b, estimates);
          });
      if (!estimates.empty() && h_.estimates) h_.estimates(estimates);
      if (n < o_.take_batch) break;
    }
  }

  void drain_topic(TopicId t, const ReaderEntry& e) {
    switch (t) {
      case TopicId::kAttitude:
        return drain<typename V::AttitudeSample>(e, h_.samples);
      case TopicId::kEstimate:
        return drain<typename V::PositionEstimate>(e, h_.estimates);
      case TopicId::kSession:
        return drain<typename V::SessionControl>(e, h_.controls);
      case TopicId::kStatus:
        return drain<typename V::SessionStatus>(e, h_.statuses);
      case TopicId::kCommand:
        return drain<typename V::SessionCommand>(e, h_.commands);
      case TopicId::kAck:
        return drain<typename V::CommandAck>(e, h_.acks);
      case TopicId::kHeartbeat:
        return drain<typename V::ServerHeartbeat>(e, h_.heartbeats);
      case TopicId::kHandOver:
        return drain<typename V::SessionHandOver>(e, h_.handovers);
      case TopicId::kShardHeartbeat:
        return drain<typename V::ShardHeartbeat>(e, h_.shard_heartbeats);
      case TopicId::kAttitudeBatch:
        return drain_attitude_batches(e);
      case TopicId::kEstimateBatch:
        return drain_estimate_batches(e);
      case TopicId::kCount:
        return;
    }
  }

  void receive_loop() {
    std::array<std::vector<ReaderEntry>, kTopicCount> readers;
    while (running_) {
      const bool woken = v_.wait();
      if (!running_) break;
      if (woken && o_.receive_coalesce.count() > 0) std::this_thread::sleep_for(o_.receive_coalesce);
      {
        std::lock_guard l(readers_mu_);  // add_regions appends
        readers = readers_;
      }
      for (TopicId t : kDrainOrder)
        for (const ReaderEntry& e : readers[static_cast<std::size_t>(t)]) drain_topic(t, e);
    }
  }

  /// Server: true for a well-formed AttitudeBatch (counted); otherwise reports
  /// it malformed (empty source, no or too many samples) and returns false.
  bool accept_batch(const BatchHeader& b) {
    if (b.source_id.empty() || b.count == 0 || b.count > kMaxBatchSamples) {
      c_.batches_malformed.fetch_add(1, std::memory_order_relaxed);
      if (h_.batch_error)
        h_.batch_error("AttitudeBatch seq " + std::to_string(b.batch_seq) + " from source '" + b.source_id +
                       "' ignored: " +
                       (b.source_id.empty() ? "empty source_id"
                        : b.count == 0      ? "no samples"
                                            : "too many samples"));
      return false;
    }
    count_batch_in(b.count);
    return true;
  }
  void count_batch_in(std::size_t samples) {
    c_.batches_in.fetch_add(1, std::memory_order_relaxed);
    c_.batch_samples_in.fetch_add(samples, std::memory_order_relaxed);
  }
  /// Counts one batch of `samples` written (ok) or a failed write; returns ok.
  bool count_batch_write(bool ok, std::size_t samples) {
    if (!ok) {
      c_.batch_write_failures.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    c_.batches_out.fetch_add(1, std::memory_order_relaxed);
    c_.batch_samples_out.fetch_add(samples, std::memory_order_relaxed);
    return true;
  }

  const TransportOptions o_;
  Handlers& h_;
  V v_;
  std::array<std::vector<Writer>, kTopicCount> writers_;  ///< per topic; per region where the plan says so
  std::vector<Writer> high_rate_, match_writers_;
  std::vector<Reader> match_readers_;
  std::mutex readers_mu_;
  std::array<std::vector<ReaderEntry>, kTopicCount> readers_;  ///< protected by readers_mu_
  SourceTable sources_;                                        ///< server: AttitudeBatch sources
  std::unique_ptr<EstimateBatcher> estimate_batcher_;          ///< server with batch
  std::unique_ptr<AttitudeBatcher> attitude_batcher_;          ///< client with batch
  std::atomic<std::uint64_t> estimate_batch_seq_{0}, attitude_batch_seq_{0};
  struct {
    std::atomic<std::uint64_t> batches_in{0}, batch_samples_in{0}, batches_out{0}, batch_samples_out{0},
        batches_malformed{0}, batch_write_failures{0};
  } c_;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

/// The role endpoints over one vendor's hooks: each exposes its role's part of the core.
template <typename V>
class ServerEndpointOf final : public ServerEndpoint {
 public:
  explicit ServerEndpointOf(const TransportOptions& o) : core_(o, handlers_) {}
  Status start() override { return core_.start(); }
  bool all_matched() const override { return core_.all_matched(); }
  void stop() override { core_.stop(); }
  bool publish(const EstimateMsg& m) override { return core_.publish(m); }
  bool publish(const SessionStatusMsg& m) override { return core_.publish(m); }
  bool publish(const CommandAck& m) override { return core_.publish(m); }
  bool publish(const HeartbeatMsg& m) override { return core_.publish(m); }
  bool publish(const HandOverMsg& m) override { return core_.publish(m); }
  bool publish(const ShardHeartbeatMsg& m) override { return core_.publish(m); }
  bool publish_to(std::uint32_t region, const SampleMsg& m) override { return core_.publish_to(region, m); }
  bool release(const std::string& vehicle_id) override { return core_.release(vehicle_id); }
  void flush() override { core_.flush(); }
  Status add_regions(const std::vector<std::uint32_t>& regions) override {
    return core_.add_regions(regions);
  }
  BatchStats batch_stats() const override { return core_.batch_stats(); }

 private:
  EndpointCore<V> core_;
};

template <typename V>
class VehicleEndpointOf final : public VehicleEndpoint {
 public:
  explicit VehicleEndpointOf(const TransportOptions& o) : core_(o, handlers_) {}
  Status start() override { return core_.start(); }
  bool all_matched() const override { return core_.all_matched(); }
  void stop() override { core_.stop(); }
  bool publish_to(std::uint32_t region, const SampleMsg& m) override { return core_.publish_to(region, m); }
  bool publish_to(std::uint32_t region, const ControlMsg& m) override { return core_.publish_to(region, m); }
  void flush() override { core_.flush(); }
  BatchStats batch_stats() const override { return core_.batch_stats(); }

 private:
  EndpointCore<V> core_;
};

template <typename V>
class OperatorEndpointOf final : public OperatorEndpoint {
 public:
  explicit OperatorEndpointOf(const TransportOptions& o) : core_(o, handlers_) {}
  Status start() override { return core_.start(); }
  bool all_matched() const override { return core_.all_matched(); }
  void stop() override { core_.stop(); }
  bool publish(const CommandMsg& m) override { return core_.publish(m); }

 private:
  EndpointCore<V> core_;
};

}  // namespace terraloc::wire
