// The session manager: one VehicleSession per vehicle id, sharded over N
// worker threads by hash(vehicle id) so each vehicle's messages are handled
// in arrival order; bounded queues in front of the workers; every sample
// answered through the estimate sink, called from the worker thread (no
// global lock on the write path). Knows nothing of DDS.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <variant>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "map/map_regions.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/bounded_queue.hpp"
#include "wire_names.hpp"
#include "session/metrics.hpp"
#include "session/region_ownership.hpp"
#include "session/session_snapshot.hpp"
#include "session/vehicle_session.hpp"

namespace terraloc::service {

struct SessionManagerOptions {
  std::size_t workers = 2;                          ///< shard threads
  std::size_t queue_capacity = 16384;               ///< messages per shard queue
  std::chrono::milliseconds enqueue_timeout{2000};  ///< producer wait when a queue is full
  double inactivity_timeout_s = 30.0;               ///< close a session silent this long (0: never)
  /// A session with no message for this long has its estimate instance
  /// released (the release sink: the DDS writer unregisters it and frees its
  /// per-vehicle state, 8 kB on Cyclone at depth 1000) until it writes again;
  /// ended sessions are released at once. 0: never (and not on end).
  double estimate_release_s = 2.0;
  bool open_on_first_sample = true;                 ///< unknown vehicles get a session with `defaults`
  double checkpoint_interval_s = 1.0;               ///< period of checkpoint batches (with a checkpoint sink)
  /// Most sessions held at once; a new vehicle past it is refused
  /// (OpenRefusal::kSessionLimit, counted and logged). Sessions restored,
  /// resumed or handed over are never refused by it. 0: sized from memory
  /// (default_max_sessions()).
  std::size_t max_sessions = 0;
  SessionDefaults defaults;

  Status IsValid() const;
};

/// Bytes one tracking session is budgeted (its tracker, queues and DDS
/// instance with history, measured in docs/PERFORMANCE.md, "Session cap").
inline constexpr std::size_t kSessionBudgetBytes = 96 * 1024;
/// The default session cap: half the memory this process may use (the least
/// of physical memory, the cgroup limit and RLIMIT_AS) over kSessionBudgetBytes,
/// clamped to [1000, 1,000,000].
std::size_t default_max_sessions();

/// What changed in one shard since its last checkpoint: snapshots of the
/// sessions that processed anything (taken on the worker) and the ids of
/// sessions that ended (closed or timed out), whose saved state is obsolete.
struct CheckpointBatch {
  std::vector<SessionSnapshot> changed;
  std::vector<std::string> ended;
};

/// Totals over all sessions, past and present.
struct SessionManagerSummary {
  std::size_t sessions_opened = 0, sessions_closed = 0, sessions_timed_out = 0, opens_refused = 0;
  std::size_t sessions_restored = 0;   ///< adopted from saved state (adopt())
  std::size_t active_sessions = 0;
  std::size_t answers = 0;
  std::size_t dropped_bad_id = 0;      ///< id empty or longer than the IDL bound
  std::size_t dropped_no_session = 0;  ///< sample for a closed vehicle with open_on_first_sample off
  std::size_t dropped_queue_full = 0;
  // Sharded servers:
  std::size_t handovers_out = 0, handovers_in = 0, handover_failures = 0;
  std::size_t forwarded = 0;          ///< samples of handed-over vehicles sent on to the new owner
  std::size_t dropped_duplicate = 0;  ///< seq already answered (at or before a hand-over's last seq)
  std::size_t resumed = 0;            ///< sessions opened from held samples (takeover or no open)
  std::size_t forfeited = 0;          ///< sessions dropped: their region was lost with the lease
  std::size_t estimates_released = 0;  ///< estimate instances released (idle or ended sessions)
  SessionCounters samples;  ///< summed over sessions
  std::string BriefReport() const;
};

/// A takeover's starting point for a vehicle: the last position a (dead)
/// server published for it, valid at sensor time t_s.
struct ResumeHint {
  PositionHint hint;
  double t_s = 0.0;
};

/// What a sharded manager needs besides the map (all must outlive it).
struct ShardContext {
  const MapRegions* regions = nullptr;
  RegionOwnership* ownership = nullptr;
  std::string server_id;
  std::function<bool(const HandOverMsg&)> handover_sink;                  ///< publish; false: keep the session
  std::function<void(std::uint32_t region, const SampleMsg&)> forward_sink;  ///< into region's partition
  std::function<std::optional<ResumeHint>(const std::string& vehicle_id)> resume_hint;
  double hold_s = 0.5;
  std::chrono::milliseconds resequence_wait{200};  ///< wait this long for a missing seq after a hand-over
};

class SessionManager {
 public:
  using EstimateSink = std::function<void(const EstimateMsg&)>;
  using AckSink = std::function<void(const CommandAck&)>;
  /// One warning line about bad input (already rate-limited per session and reason).
  using NoticeSink = std::function<void(const std::string&)>;
  using CheckpointSink = std::function<void(CheckpointBatch&&)>;
  /// Releases a vehicle's estimate instance (ServerEndpoint::release); false: not
  /// released (e.g. a muted standby), asked again later.
  using ReleaseSink = std::function<bool(const std::string& vehicle_id)>;
  using Clock = std::chrono::steady_clock;

  /// `map` and `catalog` must outlive the manager. Starts the workers.
  /// `metrics` (optional) must outlive the manager; it is bumped per sample.
  SessionManager(const AttitudeMap& map, const SensorCatalog& catalog, SessionManagerOptions opts,
                 EstimateSink sink, ServerMetrics* metrics = nullptr);
  ~SessionManager();
  SessionManager(const SessionManager&) = delete;
  SessionManager& operator=(const SessionManager&) = delete;

  /// Queue one sample / control message for its vehicle's shard. False if
  /// dropped (bad id, queue full past the timeout, or stopped).
  bool submit(SampleMsg m);
  /// Queues a batch (one lock and one wake-up per shard instead of per sample;
  /// `batch` is consumed). Returns how many were queued; the others are
  /// counted as dropped, as by submit(SampleMsg).
  std::size_t submit(std::vector<SampleMsg>& batch);
  bool submit(ControlMsg m);
  /// Queue an operator command; its CommandAck goes to the ack sink (worker thread).
  bool submit(CommandMsg m);
  /// Set before the first command is submitted.
  void set_ack_sink(AckSink sink) { ack_sink_ = std::move(sink); }
  /// Called on a worker thread after it has answered every message it took
  /// from its queue at once (the transport flushes batched writes there).
  /// Set before the first message is submitted.
  void set_batch_done(std::function<void()> f) { batch_done_ = std::move(f); }
  /// Set before the first message is submitted; called from the worker
  /// threads (estimate_release_s). Without one nothing is released.
  void set_release_sink(ReleaseSink sink) { release_sink_ = std::move(sink); }
  /// Set before the first message is submitted; called from worker and producer threads.
  void set_notice_sink(NoticeSink sink) { notice_sink_ = std::move(sink); }
  /// Sharded operation (hand-overs, held samples, region checks); set before the first submit.
  void enable_sharding(ShardContext ctx) { shard_ = std::move(ctx); }
  /// Queue a hand-over addressed to one of this server's regions.
  bool submit(HandOverMsg m);
  /// Set once, before the first message: every checkpoint_interval_s each
  /// worker hands it what changed (from the worker thread; keep it short),
  /// and a last batch from drain_and_stop().
  void set_checkpoint_sink(CheckpointSink sink);
  /// Gives a restored session to its shard; queue it before the vehicle's
  /// first message. False when stopped or the queue stayed full.
  bool adopt(std::unique_ptr<VehicleSession> session);

  /// Operator view of every open session, at most ~250 ms old, sorted by id.
  std::vector<SessionInfo> sessions() const;
  std::optional<SessionInfo> session(const std::string& vehicle_id) const;

  /// Stops accepting, lets the workers answer everything queued, joins them.
  void drain_and_stop();

  SessionManagerSummary summary() const;
  /// The session cap in force (sessions.max_sessions, or its memory-sized default).
  std::size_t max_sessions() const { return o_.max_sessions; }
  std::size_t shard_of(const std::string& vehicle_id) const;

 private:
  std::size_t active_total() const;  // sessions held, over all shards
  std::mutex admit_mu_;              // a new session's cap check and insertion
  /// Samples of a vehicle with no session yet, waiting for its hand-over.
  /// Most samples kept per vehicle of a region asked back, waiting for its session (10 s at 100 Hz).
  static constexpr std::size_t kMaxHeldAskedBack = 1000;
  struct Held {
    std::vector<SampleMsg> samples;
    Clock::time_point since;
  };
  /// A vehicle handed away: its late samples go on to `to`.
  struct Moved {
    std::uint32_t to = 0;
    std::uint64_t last_seq = 0;  ///< samples up to it were answered here; later ones follow, each once
    Clock::time_point at;
    /// Written once more kHandOverResend after the first (a receiver whose DDS
    /// reader had not matched yet lost the first; a second copy is ignored).
    std::optional<HandOverMsg> resend;
    bool forward = true;  ///< false: seen handed on by another server, whose own copy forwards
  };
  static constexpr std::chrono::milliseconds kHandOverResend{300};
  /// After a hand-over: answer in seq order from `next`, briefly waiting for gaps.
  struct Resequence {
    std::uint64_t next = 0;
    std::map<std::uint64_t, SampleMsg> waiting;
    Clock::time_point until, stalled_since;
  };
  struct Adopted {
    std::unique_ptr<VehicleSession> session;
  };
  using Item = std::variant<SampleMsg, ControlMsg, CommandMsg, HandOverMsg, Adopted>;
  struct Shard {
    Shard(std::size_t cap, double log_interval_s)
        : queue(cap), open_log(static_cast<std::size_t>(OpenRefusal::kCount), log_interval_s) {}
    BoundedQueue<Item> queue;
    LogThrottle open_log;                                             // worker thread only
    /// Hashed: the per-sample lookup was the server's largest own symbol in a
    /// 1000-vehicle profile as a std::map (string compares down the tree).
    std::unordered_map<std::string, std::unique_ptr<VehicleSession>> sessions;  // worker thread only
    std::map<std::string, Held> held;                                  // worker thread only
    std::map<std::string, Moved> moved;                                // worker thread only
    std::map<std::string, Resequence> reseq;                           // worker thread only
    mutable std::mutex stats_mu;
    SessionManagerSummary stats;  // protected by stats_mu
    mutable std::mutex snap_mu;
    std::vector<SessionInfo> snap;  // protected by snap_mu, refreshed by the worker
    std::unordered_set<std::string> dirty;  // changed since the last checkpoint (worker only)
    std::vector<std::string> ended;         // ended since the last checkpoint (worker only)
    std::thread worker;
  };

  bool enqueue(const std::string& id, Item item);
  bool valid_id(const std::string& id);  ///< counts and logs a bad one
  void run_shard(Shard& s);
  void handle(Shard& s, SampleMsg& m);
  /// `sample_follows`: an implicit open for a sample about to be answered.
  void handle(Shard& s, ControlMsg& m, bool sample_follows = false);
  void handle(Shard& s, CommandMsg& m);
  void handle(Shard& s, HandOverMsg& m);
  /// Tracks one sample of an existing session; false if the session was handed over.
  bool process(Shard& s, VehicleSession& sess, const SampleMsg& m);
  /// Moves `sess` to the server serving region `to` (its state, the samples
  /// after `last_seq` follow it); false (kept here) if it could not be sent.
  /// `answer`: the answer the hand-over follows (nullptr: a region handed back).
  bool hand_over(Shard& s, VehicleSession& sess, std::uint32_t to, std::uint64_t last_seq,
                 const EstimateMsg* answer);
  /// Forwards `m` into region `to`'s partition unless it came in it (then its
  /// holder read it too); true if forwarded.
  bool forward(std::uint32_t to, const SampleMsg& m);
  /// `m` came in a partition this server holds or is asking back (or unsharded).
  bool taken_here(const SampleMsg& m) const;
  void resequence(Shard& s, const SampleMsg& m);
  void flush_sharded(Shard& s, Clock::time_point now);
  void open_held(Shard& s, const std::string& id);
  void open_session(Shard& s, const ControlMsg& m, bool sample_follows = false);
  /// After an opened event for a session that has answered nothing yet: its
  /// estimate instance is released at once (the event stays queued until
  /// acknowledged), not after estimate_release_s: freed right away, the
  /// writer's per-vehicle block is reused by the next session's allocations
  /// instead of leaving a hole between them (RSS, docs/PERFORMANCE.md).
  void release_unanswered(Shard& s, VehicleSession& sess);
  std::uint32_t region_for(const std::optional<PositionHint>& hint) const;
  void handle(Shard& s, Adopted& m);
  void checkpoint(Shard& s);
  void mark_dirty(Shard& s, const std::string& id) {
    if (checkpointing_.load(std::memory_order_relaxed)) s.dirty.insert(id);
  }
  void refresh_snapshot(Shard& s);
  void close_session(Shard& s, const std::string& id, EstimateKind why);
  void refuse_open(Shard& s, const ControlMsg& m, OpenRefusal r, const std::string& why);
  void notice(const std::string& line) const;  ///< escapes what came from the wire
  void expire_idle(Shard& s, Clock::time_point now);
  /// Releases the estimate instances of sessions silent for estimate_release_s.
  void release_idle(Shard& s, Clock::time_point now);
  /// Releases `id`'s estimate instance now (an ended session); counts it.
  void release_now(Shard& s, const std::string& id);

  const AttitudeMap* map_;
  const SensorCatalog* catalog_;
  SessionManagerOptions o_;
  EstimateSink sink_;
  AckSink ack_sink_;
  std::function<void()> batch_done_;
  NoticeSink notice_sink_;
  ReleaseSink release_sink_;
  std::mutex bad_id_mu_;
  LogThrottle bad_id_log_;  // protected by bad_id_mu_
  std::optional<ShardContext> shard_;
  CheckpointSink checkpoint_sink_;
  std::atomic<bool> checkpointing_{false};
  ServerMetrics* metrics_;
  std::vector<std::unique_ptr<Shard>> shards_;
  std::atomic<bool> stopped_{false};
  std::atomic<std::size_t> dropped_bad_id_{0}, dropped_queue_full_{0};
};

}  // namespace terraloc::service
