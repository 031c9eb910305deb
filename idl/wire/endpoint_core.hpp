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
//   template <class Idl, class F> std::size_t take(Reader, std::size_t max, bool want_writer, F&& visit)
//     (visit(const Idl&, bool written_by_this_participant, const GuidPrefix& writer) per valid
//     sample, the writer's participant looked up if want_writer (zero if not known); returns
//     samples taken),
//   GuidPrefix own_prefix(), bool writer_reaches(Writer, const GuidPrefix&),
//   std::optional<bool> reads_own_partition(Writer default_writer, const GuidPrefix&) (answer routing:
//     whether a reader of that participant reads its answer partition; empty: none known),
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
#include <deque>
#include <functional>
#include <atomic>
#include <memory>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <shared_mutex>
#include <string>
#include <unordered_map>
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

  EndpointCore(const TransportOptions& o, Handlers& h) : o_(o), h_(h), v_(o_) {
    routing_ = o_.route_answers && !o_.security.enabled() && o_.role != TransportRole::kOperator;
  }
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
        // Answer routing: a client reads its own answer partition and the default one.
        const bool routed_in = routing_ && client &&
                               (row.topic == TopicId::kEstimate || row.topic == TopicId::kEstimateBatch);
        const std::vector<std::string> own{std::string(), answer_partition(v_.own_prefix())};
        const Result<Reader> made = v_.make_reader(row, routed_in ? &own : nullptr);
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
    const RoutePtr r = route_of_vehicle(m.vehicle_id);
    if (r == nullptr) return v_.template write<typename V::PositionEstimate>(w, m, false);
    // Session events (opened, refused, closed...) are not held back while the
    // route waits: an open's acknowledgement must not wait for the match
    // (the client re-sends the open meanwhile); the session's answers follow
    // the acknowledgement, so none can overtake it.
    // Settled lanes (every answer after the first ~0.3 s): no lock, no queued closure.
    if (const auto st = r->est.state.load(std::memory_order_acquire); st != Lane::kWaiting) {
      const bool ok = v_.template write<typename V::PositionEstimate>(st == Lane::kRouted ? r->est.w : w, m, false);
      if (st == Lane::kRouted) mark_dirty(r);
      return ok;
    }
    return through(r, false, w, [this, m](Writer to) {
      return v_.template write<typename V::PositionEstimate>(to, m, false);
    }, /*hold=*/m.kind == EstimateKind::kAnswer);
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
    if (routing_) {  // the vehicle's answer-partition writer holds its instance too
      RoutePtr r;
      {
        // The vehicle keeps its route while idle (an open acknowledged
        // before its first sample is released at once): a sweep forgets it
        // after kReleasedKeep without a sample, and its route when unused.
        std::shared_lock l(route_mu_);
        const auto it = vehicle_route_.find(vehicle_id);
        if (it != vehicle_route_.end()) {
          r = it->second.route;
          it->second.released_ns.store(steady_ns(), std::memory_order_relaxed);
        }
      }
      if (r) {
        std::lock_guard l(r->mu);
        if (r->est.state == Lane::kRouted) v_.unregister(r->est.w, vehicle_id);
      }
    }
    return v_.unregister(w, vehicle_id);
  }

  void flush() {
    if (estimate_batcher_) estimate_batcher_->flush();
    if (attitude_batcher_) attitude_batcher_->flush();
    for (const Writer w : high_rate_) v_.flush(w);
    if (routing_) {
      std::vector<RoutePtr> dirty;
      {
        std::lock_guard l(dirty_mu_);
        dirty.swap(dirty_);
      }
      for (const RoutePtr& r : dirty) {
        r->dirty.store(false, std::memory_order_release);  // a write after this marks it again
        v_.flush(r->est.w);
      }
    }
  }

  AnswerRouteStats route_stats() const {
    AnswerRouteStats st;
    std::shared_lock l(route_mu_);
    st.participants = routes_.size();
    for (const auto& [p, r] : routes_) {
      std::lock_guard rl(r->mu);
      st.routed += r->est.state == Lane::kRouted ? 1 : 0;
    }
    st.vehicles = vehicle_route_.size();
    st.swept = swept_.load(std::memory_order_relaxed);
    return st;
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
    {
      // The participant is gone with every writer and reader: the routes
      // only forget their handles.
      std::unique_lock l(route_mu_);
      for (auto& [p, r] : routes_) r->forget();
      vehicle_route_.clear();
      source_route_.clear();
      routes_.clear();
      servers_.clear();
      pending_readers_.clear();
      pending_writers_.clear();
    }
    waiting_routes_.clear();
    {
      std::lock_guard l(dirty_mu_);
      dirty_.clear();
    }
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
    const RoutePtr r = route_of_source(source);
    if (r == nullptr) return count_batch_write(v_.write_batch(w, id, seq, v), v.size());
    return through(r, true, w, [this, id, seq, v](Writer to) {
      return count_batch_write(v_.write_batch(to, id, seq, v), v.size());
    });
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
    // Answer routing (server): a vehicle's samples and session control say
    // which participant it answers to; the servers' own topics say which
    // participants are servers (their forwarded samples do not move a route).
    constexpr bool kVehicleTopic = std::is_same_v<Msg, SampleMsg> || std::is_same_v<Msg, ControlMsg>;
    constexpr bool kServerTopic = std::is_same_v<Msg, HandOverMsg> || std::is_same_v<Msg, ShardHeartbeatMsg> ||
                                  std::is_same_v<Msg, HeartbeatMsg> || std::is_same_v<Msg, EstimateMsg>;
    const bool want = routing_ && o_.role == TransportRole::kServer && (kVehicleTopic || kServerTopic);
    std::vector<Msg> batch;
    for (;;) {
      batch.clear();
      const std::size_t n =
          v_.template take<Idl>(e.reader, o_.take_batch, want, [&](const Idl& s, bool own, const GuidPrefix& from) {
            if (e.skip_own && own) return;
            batch.push_back(V::convert(s));
            if (!want) return;
            if constexpr (kVehicleTopic)
              note_route(batch.back().vehicle_id, from, std::is_same_v<Msg, ControlMsg>);
            if constexpr (kServerTopic) note_server(from);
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
          v_.template take<typename V::AttitudeBatch>(
              e.reader, o_.take_batch, routing_, [&](const auto& b, bool, const GuidPrefix& from) {
            const BatchHeader head = V::header(b);
            if (!accept_batch(head)) return;
            const std::uint32_t source = sources_.intern(head.source_id);
            if (routing_) note_source_route(source, from);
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
          v_.template take<typename V::EstimateBatch>(
              e.reader, o_.take_batch, false, [&](const auto& b, bool own, const GuidPrefix&) {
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
      if (routing_ && o_.role == TransportRole::kServer) {
        make_route_writers();
        add_route_readers();
        pump_routes();
        sweep_routes();
      }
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

  // ------------------------------------------------------------ answer routing
  /// One participant that sends vehicles' samples: its answer partition and,
  /// made on its first answer, the writers into it. Until the writer has
  /// matched that participant's reader its answers go through the default one.
  /// One writer of a route and the order of what goes through it: while
  /// kWaiting (the writer not made yet, or not matched by the participant's
  /// reader) writes are queued; then they go out in order through the route's
  /// writer (kRouted) or, when it has not matched within kRouteWait (a client
  /// that does not route), through the default writer for good (kDefault).
  /// So a vehicle's answers never pass through two writers: none overtakes another.
  struct Lane {
    enum State { kWaiting, kRouted, kDefault };
    std::atomic<State> state{kWaiting};  ///< changed under Route::mu; read without it on the answer path
    Writer w{};
    std::deque<std::function<bool(Writer)>> queue;
    std::chrono::steady_clock::time_point next_check{};
    std::chrono::steady_clock::time_point reached_since{};  ///< first seen matched (zero: not now)
    std::chrono::steady_clock::time_point next_reader_check{};  ///< after kRouteWait: readers' partitions
  };
  /// A writer counts as matched once it has reached the participant's reader
  /// for this long: the writer can learn of the reader before the reader has
  /// learnt of the writer, and a reader drops what an unknown writer sent
  /// (seen: one 256-answer batch lost across vendors).
  static constexpr std::chrono::milliseconds kMatchSettle{250};
  /// After kRouteWait unmatched, the participant's readers as discovered
  /// decide (checked once a second): none reading its answer partition (a
  /// client that does not route) → the default writer; one reading it, or
  /// none known yet (its discovery is late) → keep waiting, up to
  /// kRouteWaitMax. A timer alone was wrong both ways: with 200 participants
  /// joining at once on 2 cores route writers took longer than 5 s, even
  /// 15 s, to match, the fleet fell back to the default partition, every
  /// participant received every answer and most were lost.
  static constexpr std::chrono::seconds kRouteWait{5};
  static constexpr std::chrono::seconds kRouteWaitMax{60};
  static constexpr std::size_t kMaxRouteQueue = 20000;  ///< beyond: the default writer at once
  struct Route {
    GuidPrefix participant{};
    std::string partition;
    std::chrono::steady_clock::time_point created = std::chrono::steady_clock::now();
    std::mutex mu;  ///< the lanes
    Lane est, bat;  ///< estimates; fleet batches
    std::atomic<bool> dirty{false};  ///< written since the last flush()
    std::vector<Reader> readers;     ///< hot standby: its readers in the partition (receive thread)
    int unreached_sweeps = 0;        ///< sweeps in a row that found the participant's reader gone
    EndpointCore* core = nullptr;
    /// The last holder (a publish, flush() or the sweep) deletes the writers.
    ~Route() {
      if (core == nullptr) return;
      std::lock_guard l(core->create_mu_);
      if (est.w != Writer{}) core->v_.delete_writer(est.w);
      if (bat.w != Writer{}) core->v_.delete_writer(bat.w);
    }
    void forget() { core = nullptr; }
  };
  using RoutePtr = std::shared_ptr<Route>;

  /// Receive thread: `vehicle`'s session control (`control`) or a sample
  /// came from participant `from`. A vehicle's answers go to the participant
  /// that routed it first while that one is alive: a sample routes a vehicle
  /// only while it has no route (a session opened by its first sample, a
  /// restored session, a route swept after its participant left); session
  /// control from another participant moves the route only when the current
  /// one's reader is gone (a vehicle reconnecting as a new participant). So
  /// a second participant writing under the same id does not take the
  /// answers away.
  void note_route(const std::string& vehicle, const GuidPrefix& from, bool control) {
    if (from == GuidPrefix{}) return;
    RoutePtr current;
    {
      std::shared_lock l(route_mu_);
      if (servers_.count(from)) return;  // a server forwarding a late sample
      const auto it = vehicle_route_.find(vehicle);
      if (it != vehicle_route_.end()) {
        if (!control || it->second.route->participant == from) {
          if (it->second.released_ns.load(std::memory_order_relaxed) != 0)
            it->second.released_ns.store(0, std::memory_order_relaxed);  // in use again
          return;
        }
        current = it->second.route;
      }
    }
    if (current) {
      std::lock_guard l(current->mu);
      if (current->est.state == Lane::kRouted && v_.writer_reaches(current->est.w, current->participant))
        return;  // still there
    }
    std::unique_lock l(route_mu_);
    const auto it = vehicle_route_.find(vehicle);
    if (it != vehicle_route_.end() && it->second.route != current) return;  // moved meanwhile
    VehicleRoute& vr = vehicle_route_[vehicle];
    vr.route = route_for(from);
    vr.released_ns.store(0, std::memory_order_relaxed);
  }
  void note_source_route(std::uint32_t source, const GuidPrefix& from) {
    if (from == GuidPrefix{}) return;
    {
      std::shared_lock l(route_mu_);
      const auto it = source_route_.find(source);
      if (it != source_route_.end() && it->second->participant == from) return;
    }
    std::unique_lock l(route_mu_);
    source_route_[source] = route_for(from);
  }
  void note_server(const GuidPrefix& from) {
    if (from == GuidPrefix{}) return;
    {
      std::shared_lock l(route_mu_);
      if (servers_.count(from)) return;
    }
    std::unique_lock l(route_mu_);
    servers_.insert(from);
  }
  /// route_mu_ held exclusively.
  RoutePtr route_for(const GuidPrefix& p) {
    RoutePtr& r = routes_[p];
    if (!r) {
      r = std::make_shared<Route>();
      r->participant = p;
      r->partition = answer_partition(p);
      r->core = this;
      pending_writers_.push_back(r);                       // made by the receive loop
      if (o_.hot_standby) pending_readers_.push_back(r);  // receive thread only
    }
    return r;
  }

  RoutePtr route_of_vehicle(const std::string& vehicle) const {
    if (!routing_ || o_.role != TransportRole::kServer) return nullptr;
    std::shared_lock l(route_mu_);
    const auto it = vehicle_route_.find(vehicle);
    return it == vehicle_route_.end() ? nullptr : it->second.route;
  }
  RoutePtr route_of_source(std::uint32_t source) const {
    if (!routing_) return nullptr;
    std::shared_lock l(route_mu_);
    const auto it = source_route_.find(source);
    return it == source_route_.end() ? nullptr : it->second;
  }

  /// Writes through the route's lane (estimates or batches): at once once
  /// routed, queued while waiting, through `def` after falling back.
  bool through(const RoutePtr& r, bool batch, Writer def, std::function<bool(Writer)> write, bool hold = true) {
    std::unique_lock l(r->mu);
    Lane& ln = batch ? r->bat : r->est;
    if (ln.state == Lane::kWaiting) advance(*r, ln, def, std::chrono::steady_clock::now());
    if (ln.state == Lane::kWaiting && !hold) {
      l.unlock();
      return write(def);
    }
    switch (ln.state) {
      case Lane::kRouted: {
        const Writer w = ln.w;
        l.unlock();
        const bool ok = write(w);
        if (!batch) mark_dirty(r);  // after the write: a flush() in between would leave it queued
        return ok;
      }
      case Lane::kDefault:
        l.unlock();
        return write(def);
      case Lane::kWaiting:
        break;
    }
    if (ln.queue.size() < kMaxRouteQueue) {
      ln.queue.push_back(std::move(write));
      if (ln.queue.size() == 1) waiting_.fetch_add(1, std::memory_order_relaxed);
      return true;
    }
    fall_back(ln, def);
    l.unlock();
    return write(def);
  }
  /// r.mu held: a waiting lane whose writer now reaches the participant sends
  /// its queue through it; one waiting past kRouteWait, through `def`.
  void advance(Route& r, Lane& ln, Writer def, std::chrono::steady_clock::time_point now) {
    if (ln.w != Writer{} && now >= ln.next_check) {
      ln.next_check = now + std::chrono::milliseconds(10);
      if (!v_.writer_reaches(ln.w, r.participant)) {
        ln.reached_since = {};
      } else if (ln.reached_since == std::chrono::steady_clock::time_point{}) {
        ln.reached_since = now;
      } else if (now - ln.reached_since >= kMatchSettle) {
        drain_lane(ln, ln.w);
        ln.state = Lane::kRouted;
        if (&ln == &r.est) v_.flush(ln.w);
        return;
      }
    }
    if (now - r.created <= kRouteWait || now < ln.next_reader_check) return;
    ln.next_reader_check = now + std::chrono::seconds(1);
    const std::optional<bool> reads = v_.reads_own_partition(writer(TopicId::kEstimate), r.participant);
    if ((reads.has_value() && !*reads) || now - r.created > kRouteWaitMax) fall_back(ln, def);
  }
  void fall_back(Lane& ln, Writer def) {
    drain_lane(ln, def);
    ln.state = Lane::kDefault;
    v_.flush(def);
  }
  void drain_lane(Lane& ln, Writer to) {
    if (ln.queue.empty()) return;
    for (auto& write : ln.queue) write(to);
    ln.queue.clear();
    waiting_.fetch_sub(1, std::memory_order_relaxed);
  }
  void mark_dirty(const RoutePtr& r) {
    if (!r->dirty.exchange(true, std::memory_order_acq_rel)) {
      std::lock_guard l(dirty_mu_);
      dirty_.push_back(r);
    }
  }

  /// Receive thread: the writers of new routes (made here, never inside a
  /// take), and the lanes still waiting moved on (at most every 10 ms).
  void make_route_writers() {
    std::vector<RoutePtr> todo;
    {
      std::unique_lock l(route_mu_);
      todo.swap(pending_writers_);
    }
    for (const RoutePtr& r : todo) {
      waiting_routes_.push_back(r);
      for (const PlanRow& row : plan_for(o_)) {
        if (row.dir != Direction::kWrite || (row.topic != TopicId::kEstimate && row.topic != TopicId::kEstimateBatch))
          continue;
        Result<Writer> made = Error{""};
        {
          std::lock_guard l(create_mu_);
          made = v_.make_writer(row, &r->partition);
        }
        std::lock_guard l(r->mu);
        Lane& ln = row.topic == TopicId::kEstimate ? r->est : r->bat;
        if (made)
          ln.w = *made;
        else
          fall_back(ln, writer(row.topic));  // no writer: the default partition for good
      }
    }
  }
  void pump_routes() {
    const auto now = std::chrono::steady_clock::now();
    if (waiting_routes_.empty() || now < next_pump_) return;
    next_pump_ = now + std::chrono::milliseconds(10);
    for (auto it = waiting_routes_.begin(); it != waiting_routes_.end();) {
      Route& r = **it;
      bool settled = false;
      {
        std::lock_guard l(r.mu);
        if (r.est.state == Lane::kWaiting) advance(r, r.est, writer(TopicId::kEstimate), now);
        if (o_.batch && r.bat.state == Lane::kWaiting) advance(r, r.bat, writer(TopicId::kEstimateBatch), now);
        settled = r.est.state != Lane::kWaiting && (!o_.batch || r.bat.state != Lane::kWaiting);
      }
      it = settled ? waiting_routes_.erase(it) : std::next(it);
    }
  }

  /// Receive thread, hot standby: read what the active server delivers in
  /// every participant's answer partition too.
  void add_route_readers() {
    std::vector<RoutePtr> todo;
    {
      std::unique_lock l(route_mu_);
      todo.swap(pending_readers_);
    }
    for (const RoutePtr& r : todo) {
      const std::vector<std::string> partitions{r->partition};
      for (const PlanRow& row : plan_for(o_)) {
        if (row.dir != Direction::kRead || row.per_region ||
            (row.topic != TopicId::kEstimate && row.topic != TopicId::kEstimateBatch))
          continue;
        const Result<Reader> made = v_.make_reader(row, &partitions);
        if (!made) continue;  // the default partition still shows what was delivered before routing
        r->readers.push_back(*made);
        std::lock_guard l(readers_mu_);
        readers_[static_cast<std::size_t>(row.topic)].push_back({*made, row.qos.others_only});
      }
    }
  }

  /// Receive thread, every 10 s: routes no vehicle and no batch source uses
  /// any more (their sessions ended or went idle: release(), Cyclone) or whose
  /// participant has gone (Fast DDS and Cyclone) are deleted with their
  /// writers and readers, so participants that come and go leave nothing.
  void sweep_routes() {
    const auto now = std::chrono::steady_clock::now();
    if (now < next_sweep_) return;
    next_sweep_ = now + std::chrono::seconds(10);
    // A matched route whose participant's reader is gone (the vehicle process
    // ended: lease expired) at two sweeps in a row is dropped with its vehicles.
    std::vector<RoutePtr> ready;
    {
      std::shared_lock l(route_mu_);
      for (const auto& [p, r] : routes_) ready.push_back(r);
    }
    std::set<const Route*> departed;
    for (const RoutePtr& r : ready) {
      bool reaches = false;
      {
        std::lock_guard l(r->mu);
        if (r->est.state != Lane::kRouted) continue;
        reaches = v_.writer_reaches(r->est.w, r->participant);
      }
      if (reaches) {
        r->unreached_sweeps = 0;
      } else if (++r->unreached_sweeps >= 2) {
        departed.insert(r.get());
      }
    }
    std::vector<RoutePtr> gone;
    {
      std::unique_lock l(route_mu_);
      const std::int64_t forget_before =
          steady_ns() - std::chrono::duration_cast<std::chrono::nanoseconds>(kReleasedKeep).count();
      for (auto it = vehicle_route_.begin(); it != vehicle_route_.end();) {
        const std::int64_t released = it->second.released_ns.load(std::memory_order_relaxed);
        const bool forget = departed.count(it->second.route.get()) || (released != 0 && released < forget_before);
        it = forget ? vehicle_route_.erase(it) : std::next(it);
      }
      if (!departed.empty()) {
        for (auto it = source_route_.begin(); it != source_route_.end();)
          it = departed.count(it->second.get()) ? source_route_.erase(it) : std::next(it);
      }
      std::set<const Route*> used;
      for (const auto& [v, r] : vehicle_route_) used.insert(r.route.get());
      for (const auto& [s, r] : source_route_) used.insert(r.get());
      for (auto it = routes_.begin(); it != routes_.end();) {
        if (used.count(it->second.get()) ||
            std::find(pending_readers_.begin(), pending_readers_.end(), it->second) != pending_readers_.end() ||
            std::find(pending_writers_.begin(), pending_writers_.end(), it->second) != pending_writers_.end()) {
          ++it;
          continue;
        }
        gone.push_back(std::move(it->second));
        it = routes_.erase(it);
      }
    }
    for (const RoutePtr& r : gone) {
      if (r->readers.empty()) continue;
      {
        std::lock_guard l(readers_mu_);
        for (auto& list : readers_)
          list.erase(std::remove_if(list.begin(), list.end(),
                                    [&](const ReaderEntry& e) {
                                      return std::find(r->readers.begin(), r->readers.end(), e.reader) !=
                                             r->readers.end();
                                    }),
                     list.end());
      }
      for (const Reader rd : r->readers) v_.delete_reader(rd);
      r->readers.clear();
    }
    swept_.fetch_add(gone.size(), std::memory_order_relaxed);
  }  // the writers go with the last holder of each route (a publish may hold one)

  bool routing_ = false;  ///< route_answers, unsecured, server or client
  mutable std::shared_mutex route_mu_;
  std::map<GuidPrefix, RoutePtr> routes_;                     ///< route_mu_
  /// A vehicle's route; released_ns: when its estimate instance was
  /// released (idle or ended; steady clock), 0 while in use.
  struct VehicleRoute {
    RoutePtr route;
    std::atomic<std::int64_t> released_ns{0};
  };
  /// A released vehicle keeps its route this long without a sample (sweeps
  /// every 10 s): a vehicle waiting between its open and its first sample,
  /// or stopped for a while, does not have its route made anew.
  static constexpr std::chrono::seconds kReleasedKeep{30};
  static std::int64_t steady_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  std::unordered_map<std::string, VehicleRoute> vehicle_route_;  ///< route_mu_
  std::unordered_map<std::uint32_t, RoutePtr> source_route_; ///< batch source → route; route_mu_
  std::set<GuidPrefix> servers_;                              ///< route_mu_
  std::vector<RoutePtr> pending_readers_;                     ///< route_mu_ (hot standby)
  std::vector<RoutePtr> pending_writers_;                     ///< route_mu_
  std::atomic<int> waiting_{0};  ///< lanes with a queue
  std::chrono::steady_clock::time_point next_pump_{};  ///< receive thread
  std::vector<RoutePtr> waiting_routes_;               ///< receive thread: lanes not settled yet
  std::mutex create_mu_;
  std::mutex dirty_mu_;
  std::vector<RoutePtr> dirty_;  ///< dirty_mu_
  std::chrono::steady_clock::time_point next_sweep_{};  ///< receive thread
  std::atomic<std::uint64_t> swept_{0};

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
  AnswerRouteStats route_stats() const override { return core_.route_stats(); }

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
