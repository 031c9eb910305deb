// Cyclone DDS C-API transport: participant, three topics, the role's readers
// and writers with explicit QoS, and one WaitSet thread taking loaned batches.
#include "dds/cyclone_transport.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "dds/batching.hpp"
#include "dds/cyclone_convert.hpp"
#include "dds/security.hpp"

namespace terraloc::service {
namespace {

/// Owns one dds_qos_t.
struct Qos {
  dds_qos_t* q = dds_create_qos();
  ~Qos() { dds_delete_qos(q); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  Qos() = default;
};

void common_qos(dds_qos_t* q, const TransportOptions& o, int32_t depth) {
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(o.max_blocking.count()));
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
  dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(q, 1, &xcdr1);  // Fast DDS 2.9 reads XCDR1 only
}

/// Writes `sample` as a right-sized serialized copy. Cyclone serializes a
/// sample of more than ~128 bytes into a buffer it grows in 4 KiB steps and
/// keeps that buffer as the sample, so a transient-local writer holds 4 KiB
/// per instance for a ~300-byte SessionStatus. `type` must be the writer's
/// sertype (else dds_writecdr converts back through a full-size buffer).
dds_return_t write_compact(dds_entity_t writer, const ddsi_sertype* type, const void* sample) {
  ddsi_serdata* full = ddsi_serdata_from_sample(type, SDK_DATA, sample);
  if (full == nullptr) return DDS_RETCODE_BAD_PARAMETER;
  const uint32_t size = ddsi_serdata_size(full);
  ddsrt_iovec_t iov;
  ddsi_serdata* ref = ddsi_serdata_to_ser_ref(full, 0, size, &iov);
  ddsi_serdata* compact = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, size);
  ddsi_serdata_to_ser_unref(ref, &iov);
  ddsi_serdata_unref(full);
  if (compact == nullptr) return DDS_RETCODE_ERROR;
  return dds_writecdr(writer, compact);  // consumes the reference
}

// One explicitly configured Cyclone domain per domain id in this process,
// shared by the transports on it: Cyclone refuses a second
// dds_create_domain for an id, and deleting a domain deletes every
// participant in it. The first transport's lease applies to all of them; a
// domain that already exists implicitly (a participant created without a
// lease) is used as it is.
class DomainShare {
 public:
  static dds_return_t acquire(std::uint32_t id, const std::string& config) {
    std::lock_guard l(mu());
    Entry& e = table()[id];
    if (e.refs++ > 0) return DDS_RETCODE_OK;
    e.entity = dds_create_domain(id, config.c_str());
    if (e.entity == DDS_RETCODE_PRECONDITION_NOT_MET) e.entity = 0;  // exists already: not ours to delete
    if (e.entity < 0) {
      const dds_return_t rc = e.entity;
      table().erase(id);
      return rc;
    }
    return DDS_RETCODE_OK;
  }
  static void release(std::uint32_t id) {
    std::lock_guard l(mu());
    auto it = table().find(id);
    if (it == table().end() || --it->second.refs > 0) return;
    if (it->second.entity > 0) dds_delete(it->second.entity);
    table().erase(it);
  }

 private:
  struct Entry {
    dds_entity_t entity = 0;
    int refs = 0;
  };
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static std::map<std::uint32_t, Entry>& table() {
    static std::map<std::uint32_t, Entry> t;
    return t;
  }
};

class CycloneTransport final : public Transport {
 public:
  explicit CycloneTransport(TransportOptions o) : o_(o) {}
  ~CycloneTransport() override { stop(); }

  bool start(std::string* why) override {
    if (!o_.IsValid(why)) return false;
    if (o_.lease_duration_s > 0) {
      // The lease is domain configuration in Cyclone: the environment's file(s) plus a fragment.
      const char* env = std::getenv("CYCLONEDDS_URI");
      std::string cfg = env && *env ? std::string(env) + "," : std::string();
      cfg += "<CycloneDDS><Domain id=\"any\"><Discovery><LeaseDuration>" +
             std::to_string(static_cast<long long>(o_.lease_duration_s * 1000)) +
             "ms</LeaseDuration></Discovery></Domain></CycloneDDS>";
      const dds_return_t rc = DomainShare::acquire(o_.domain, cfg);
      if (rc < 0) return fail(why, "dds_create_domain (lease_duration_s)", rc);
      domain_held_ = true;
    }
    Qos pq;
    for (const auto& [name, value] : security_properties(o_.vendor, o_.security))
      dds_qset_prop(pq.q, name.c_str(), value.c_str());
    pp_ = dds_create_participant(o_.domain, pq.q, nullptr);
    if (pp_ < 0)
      return fail(why,
                  o_.security.enabled()
                      ? "dds_create_participant (secured: see the DDS log above for the rejected document)"
                      : "dds_create_participant",
                  pp_);
    // Only the role's topics: with DDS Security a participant may create a
    // topic only if its permissions grant it.
    const bool server = o_.role == TransportRole::kServer;
    const bool vehicle_topics = o_.role != TransportRole::kOperator;
    const bool operator_topics = o_.role != TransportRole::kClient;
    Qos xcdr1_topic;  // every XCDR1 writer of such a topic shares its sertype (write_compact, probe_type)
    {
      dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
      dds_qset_data_representation(xcdr1_topic.q, 1, &xcdr1);
    }
    if (vehicle_topics) {
      t_att_ = dds_create_topic(pp_, &terraloc_AttitudeSample_desc, kAttitudeTopic, nullptr, nullptr);
      t_est_ = dds_create_topic(pp_, &terraloc_PositionEstimate_desc, kEstimateTopic, xcdr1_topic.q, nullptr);
      t_ses_ = dds_create_topic(pp_, &terraloc_SessionControl_desc, kSessionTopic, nullptr, nullptr);
    }
    if (operator_topics) {
      t_stat_ = dds_create_topic(pp_, &terraloc_SessionStatus_desc, kStatusTopic, xcdr1_topic.q, nullptr);
      t_cmd_ = dds_create_topic(pp_, &terraloc_SessionCommand_desc, kCommandTopic, nullptr, nullptr);
      t_ack_ = dds_create_topic(pp_, &terraloc_CommandAck_desc, kAckTopic, nullptr, nullptr);
    }
    for (dds_entity_t t : {t_att_, t_est_, t_ses_, t_stat_, t_cmd_, t_ack_})
      if (t < 0) return fail(why, "dds_create_topic", t);
    const bool batch = o_.batch && vehicle_topics;
    if (batch) {
      t_attb_ = dds_create_topic(pp_, &terraloc_AttitudeBatch_desc, kAttitudeBatchTopic, xcdr1_topic.q, nullptr);
      t_estb_ = dds_create_topic(pp_, &terraloc_EstimateBatch_desc, kEstimateBatchTopic, xcdr1_topic.q, nullptr);
      if (t_attb_ < 0 || t_estb_ < 0) return fail(why, "dds_create_topic (batch)", t_attb_ < 0 ? t_attb_ : t_estb_);
    }
    const bool sharded = o_.regions > 0;
    if (sharded && server) {
      t_ho_ = dds_create_topic(pp_, &terraloc_SessionHandOver_desc, kHandOverTopic, nullptr, nullptr);
      t_shb_ = dds_create_topic(pp_, &terraloc_ShardHeartbeat_desc, kShardHeartbeatTopic, nullptr, nullptr);
      if (t_ho_ < 0 || t_shb_ < 0) return fail(why, "dds_create_topic", t_ho_ < 0 ? t_ho_ : t_shb_);
    }
    ws_ = dds_create_waitset(pp_);
    wake_ = dds_create_guardcondition(pp_);
    dds_waitset_attach(ws_, wake_, 0);
    if (server) {
      if (!sharded) {
        std::lock_guard l(readers_mu_);
        r_att_.push_back(make_reader(pp_, t_att_, o_.history_depth));
        r_ses_.push_back(make_reader(pp_, t_ses_, o_.control_depth));
        if (r_att_[0] < 0 || r_ses_[0] < 0) return fail(why, "create reader", -1);
      } else {
        for (std::uint32_t r = 0; r < o_.regions; ++r) {
          const dds_entity_t pub = partition_publisher(region_partition(r));
          w_att_.push_back(make_writer(pub, t_att_, o_.history_depth));
          if (w_att_.back() < 0) return fail(why, "create region writer", w_att_.back());
        }
        if (!o_.subscribe_regions.empty() && !add_regions(o_.subscribe_regions, why)) return false;
        w_ho_ = make_writer(pp_, t_ho_, o_.control_depth);
        r_ho_ = make_reader(pp_, t_ho_, o_.control_depth);
        w_shb_ = make_writer(pp_, t_shb_, 1);
        r_shb_ = make_reader(pp_, t_shb_, 1);
        r_stat_ = make_durable_reader(t_stat_, 1);  // last position of every session, for takeovers
        if (w_ho_ < 0 || r_ho_ < 0 || w_shb_ < 0 || r_shb_ < 0 || r_stat_ < 0)
          return fail(why, "create hand-over/heartbeat reader/writer", -1);
      }
      w_est_ = make_writer(pp_, t_est_, o_.estimate_writer_depth(), /*max_instances=*/0, /*autodispose=*/false);
      if (batch) {
        if (!sharded) {  // sharded: per region partition, add_regions()
          std::lock_guard l(readers_mu_);
          r_attb_.push_back(make_reader(pp_, t_attb_, o_.batch_depth));
          if (r_attb_.back() < 0) return fail(why, "create batch reader", r_attb_.back());
        }
        w_estb_ = make_writer(pp_, t_estb_, o_.batch_depth, kMaxBatchSources);
        if (w_estb_ < 0) return fail(why, "create batch writer", w_estb_);
        estimate_batcher_ = std::make_unique<EstimateBatcher>(
            [this](std::uint32_t source, const std::vector<EstimateMsg>& v) { return write_estimate_batch(source, v); });
      }
      r_cmd_ = make_durable_reader(t_cmd_, o_.control_depth);
      w_ack_ = make_durable_writer(t_ack_, o_.control_depth);
      w_stat_ = make_durable_writer(t_stat_, 1);
      for (dds_entity_t e : {w_est_, r_cmd_, w_ack_, w_stat_})
        if (e < 0) return fail(why, "create reader/writer", e);
      if (!o_.security.enabled()) {
        const terraloc_SessionStatus status{};  // bounded strings are char arrays: empty
        const terraloc_PositionEstimate estimate{};
        stat_type_ = probe_type(t_stat_, &status, true);
        est_type_ = probe_type(t_est_, &estimate, false);
      }
      if (o_.hot_standby) {
        // Other servers' heartbeats and estimates only (not this participant's).
        t_hb_ = dds_create_topic(pp_, &terraloc_ServerHeartbeat_desc, kHeartbeatTopic, nullptr, nullptr);
        if (t_hb_ < 0) return fail(why, "dds_create_topic", t_hb_);
        w_hb_ = make_writer(pp_, t_hb_, 1);
        r_hb_ = make_reader(pp_, t_hb_, 1, true);
        r_est_ = make_reader(pp_, t_est_, o_.history_depth, true);
        if (w_hb_ < 0 || r_hb_ < 0 || r_est_ < 0) return fail(why, "create hot-standby reader/writer", -1);
        if (batch) {  // batched answers the active server delivered, too
          r_estb_ = make_reader(pp_, t_estb_, o_.batch_depth, true);
          if (r_estb_ < 0) return fail(why, "create hot-standby batch reader", r_estb_);
        }
      }
    } else if (o_.role == TransportRole::kOperator) {
      w_cmd_ = make_durable_writer(t_cmd_, o_.control_depth);
      r_ack_ = make_durable_reader(t_ack_, o_.control_depth);
      r_stat_ = make_durable_reader(t_stat_, 1);
      for (dds_entity_t e : {w_cmd_, r_ack_, r_stat_})
        if (e < 0) return fail(why, "create reader/writer", e);
    } else {
      for (std::uint32_t r = 0; r < std::max<std::uint32_t>(o_.regions, 1); ++r) {
        const dds_entity_t pub = sharded ? partition_publisher(region_partition(r)) : pp_;
        w_att_.push_back(make_writer(pub, t_att_, o_.history_depth));
        w_ses_.push_back(make_writer(pub, t_ses_, o_.control_depth));
        if (pub < 0 || w_att_.back() < 0 || w_ses_.back() < 0) return fail(why, "create writer", -1);
        if (batch) {  // one AttitudeBatch writer per region, like the attitude writers
          w_attb_.push_back(make_writer(pub, t_attb_, o_.batch_depth, 1));
          if (w_attb_.back() < 0) return fail(why, "create batch writer", w_attb_.back());
        }
      }
      r_est_ = make_reader(pp_, t_est_, o_.history_depth);
      if (r_est_ < 0) return fail(why, "create reader", r_est_);
      if (batch) {
        r_estb_ = make_reader(pp_, t_estb_, o_.batch_depth);
        if (r_estb_ < 0) return fail(why, "create batch reader", r_estb_);
        attitude_batcher_ = std::make_unique<AttitudeBatcher>(
            w_attb_.size(),
            [this](std::uint32_t r, const std::vector<SampleMsg>& v) { return write_attitude_batch(r, v); });
      }
    }
    for (dds_entity_t r : {r_est_, r_cmd_, r_ack_, r_stat_, r_ho_, r_shb_, r_hb_, r_estb_})
      if (r > 0) dds_waitset_attach(ws_, dds_create_readcondition(r, DDS_ANY_STATE), r);
    {
      std::lock_guard l(readers_mu_);
      for (dds_entity_t r : r_att_) dds_waitset_attach(ws_, dds_create_readcondition(r, DDS_ANY_STATE), r);
      for (dds_entity_t r : r_ses_) dds_waitset_attach(ws_, dds_create_readcondition(r, DDS_ANY_STATE), r);
      for (dds_entity_t r : r_attb_) dds_waitset_attach(ws_, dds_create_readcondition(r, DDS_ANY_STATE), r);
    }
    running_ = true;
    thread_ = std::thread([this] { receive_loop(); });
    return true;
  }

  bool publish(const EstimateMsg& m) override {
    if (w_est_ <= 0 || !fits_bounds(m)) return false;
    if (estimate_batcher_ && m.source != kNoBatchSource && m.kind == EstimateKind::kAnswer)
      return estimate_batcher_->append(m);
    terraloc_PositionEstimate s;
    cyclone::to_idl(m, s);
    // Right-sized (~170 B instead of a 4 KiB buffer per answer held until acknowledged).
    return (est_type_ != nullptr ? write_compact(w_est_, est_type_, &s) : dds_write(w_est_, &s)) == DDS_RETCODE_OK;
  }
  bool release(const std::string& vehicle_id) override {
    if (w_est_ <= 0 || vehicle_id.empty() || vehicle_id.size() > kMaxVehicleIdLength) return false;
    terraloc_PositionEstimate key{};
    EstimateMsg m;
    m.vehicle_id = vehicle_id;
    cyclone::to_idl(m, key);
    // Unregister (dds_whc.c: drops the instance's index node and key map
    // reference; unacknowledged samples stay until acknowledged).
    const dds_return_t rc = dds_unregister_instance(w_est_, &key);
    return rc == DDS_RETCODE_OK || rc == DDS_RETCODE_PRECONDITION_NOT_MET;  // not registered: nothing held
  }
  bool publish(const SampleMsg& m) override { return publish_to(0, m); }
  bool publish(const ControlMsg& m) override { return publish_to(0, m); }
  bool publish_to(std::uint32_t region, const SampleMsg& m) override {
    const std::size_t i = o_.regions > 0 ? region : 0;
    if (i >= w_att_.size() || !fits_bounds(m)) return false;
    if (attitude_batcher_) return attitude_batcher_->append(static_cast<std::uint32_t>(i), m);
    terraloc_AttitudeSample s;
    cyclone::to_idl(m, s);
    return dds_write(w_att_[i], &s) == DDS_RETCODE_OK;
  }
  bool publish_to(std::uint32_t region, const ControlMsg& m) override {
    const std::size_t i = o_.regions > 0 ? region : 0;
    if (i >= w_ses_.size() || !fits_bounds(m)) return false;
    terraloc_SessionControl s;
    cyclone::to_idl(m, s);
    return write_now(w_ses_[i], &s);
  }
  bool publish(const HandOverMsg& m) override {
    if (w_ho_ <= 0 || !fits_bounds(m)) return false;
    terraloc_SessionHandOver s;
    cyclone::to_idl(m, s);
    return write_now(w_ho_, &s);
  }
  bool publish(const ShardHeartbeatMsg& m) override {
    if (w_shb_ <= 0 || !fits_bounds(m)) return false;
    terraloc_ShardHeartbeat s;
    cyclone::to_idl(m, s);
    return write_now(w_shb_, &s);
  }

  bool add_regions(const std::vector<std::uint32_t>& regions, std::string* why) override {
    if (o_.role != TransportRole::kServer || o_.regions == 0 || regions.empty()) {
      if (why) *why = "add_regions needs a sharded server transport and at least one region";
      return false;
    }
    std::vector<std::string> names;
    for (std::uint32_t r : regions) {
      if (r >= o_.regions) {
        if (why) *why = "region " + std::to_string(r) + " is not below the region count";
        return false;
      }
      names.push_back(region_partition(r));
    }
    std::vector<const char*> ps;
    for (const auto& n : names) ps.push_back(n.c_str());
    Qos q;
    dds_qset_partition(q.q, static_cast<uint32_t>(ps.size()), ps.data());
    const dds_entity_t sub = dds_create_subscriber(pp_, q.q, nullptr);
    if (sub < 0) return fail(why, "dds_create_subscriber", sub);
    const dds_entity_t ra = make_reader(sub, t_att_, o_.history_depth);
    const dds_entity_t rs = make_reader(sub, t_ses_, o_.control_depth);
    if (ra < 0 || rs < 0) return fail(why, "create region reader", ra < 0 ? ra : rs);
    const dds_entity_t rb = t_attb_ > 0 ? make_reader(sub, t_attb_, o_.batch_depth) : 0;
    if (rb < 0) return fail(why, "create region batch reader", rb);
    std::lock_guard l(readers_mu_);
    r_att_.push_back(ra);
    r_ses_.push_back(rs);
    if (rb > 0) r_attb_.push_back(rb);
    if (running_) {  // start() attaches the initial ones
      dds_waitset_attach(ws_, dds_create_readcondition(ra, DDS_ANY_STATE), ra);
      dds_waitset_attach(ws_, dds_create_readcondition(rs, DDS_ANY_STATE), rs);
      if (rb > 0) dds_waitset_attach(ws_, dds_create_readcondition(rb, DDS_ANY_STATE), rb);
    }
    return true;
  }

  bool publish(const SessionStatusMsg& m) override {
    if (w_stat_ <= 0 || !fits_bounds(m)) return false;
    terraloc_SessionStatus s;
    cyclone::to_idl(m, s);
    return sent(w_stat_,
                stat_type_ != nullptr ? write_compact(w_stat_, stat_type_, &s) : dds_write(w_stat_, &s));
  }
  bool publish(const CommandMsg& m) override {
    if (w_cmd_ <= 0 || !fits_bounds(m)) return false;
    terraloc_SessionCommand s;
    cyclone::to_idl(m, s);
    return write_now(w_cmd_, &s);
  }
  bool publish(const CommandAck& m) override {
    if (w_ack_ <= 0 || !fits_bounds(m)) return false;
    terraloc_CommandAck s;
    cyclone::to_idl(m, s);
    return write_now(w_ack_, &s);
  }
  bool publish(const HeartbeatMsg& m) override {
    if (w_hb_ <= 0 || !fits_bounds(m)) return false;
    terraloc_ServerHeartbeat s;
    cyclone::to_idl(m, s);
    return write_now(w_hb_, &s);
  }

  /// Low-rate writers (session control, status, commands, heartbeats, hand-
  /// overs) send at once: with Cyclone's Internal/WriteBatch a write waits in
  /// its writer's queue until that writer is flushed, and only the high-rate
  /// writers are flushed per burst (flush()).
  static bool write_now(dds_entity_t w, const void* sample) { return sent(w, dds_write(w, sample)); }
  /// Flushes low-rate writer `w` after a write that returned `rc`.
  static bool sent(dds_entity_t w, dds_return_t rc) {
    dds_write_flush(w);
    return rc == DDS_RETCODE_OK;
  }

  void flush() override {
    if (estimate_batcher_) estimate_batcher_->flush();
    if (attitude_batcher_) attitude_batcher_->flush();
    // The role's high-rate writers: estimates on a server, attitude on a client.
    if (w_est_ > 0) dds_write_flush(w_est_);
    for (dds_entity_t w : w_att_) dds_write_flush(w);
    if (w_estb_ > 0) dds_write_flush(w_estb_);
    for (dds_entity_t w : w_attb_) dds_write_flush(w);
  }

  /// Operator entities count only for the operator role (a server runs
  /// without operators).
  bool all_matched() const override {
    std::vector<dds_entity_t> ws{w_est_, w_cmd_};
    if (o_.role == TransportRole::kClient) {  // a server's region writers only forward
      ws.insert(ws.end(), w_att_.begin(), w_att_.end());
      ws.insert(ws.end(), w_ses_.begin(), w_ses_.end());
      ws.insert(ws.end(), w_attb_.begin(), w_attb_.end());
    }
    for (dds_entity_t w : ws) {
      if (w <= 0) continue;
      dds_publication_matched_status_t st;
      if (dds_get_publication_matched_status(w, &st) != DDS_RETCODE_OK || st.current_count == 0) return false;
    }
    for (dds_entity_t r : {r_est_, r_ack_, r_estb_}) {
      if (r <= 0 || (r != r_ack_ && o_.role == TransportRole::kServer)) continue;
      dds_subscription_matched_status_t st;
      if (dds_get_subscription_matched_status(r, &st) != DDS_RETCODE_OK || st.current_count == 0)
        return false;
    }
    return true;
  }

  void stop() override {
    if (running_.exchange(false)) {
      dds_set_guardcondition(wake_, true);
      if (thread_.joinable()) thread_.join();
    }
    if (pp_ > 0) dds_delete(pp_);  // deletes every contained entity
    pp_ = 0;
    if (domain_held_) DomainShare::release(o_.domain);
    domain_held_ = false;
    w_est_ = r_est_ = 0;
    w_hb_ = r_hb_ = 0;
    w_stat_ = r_stat_ = w_cmd_ = r_cmd_ = w_ack_ = r_ack_ = 0;
    w_ho_ = r_ho_ = w_shb_ = r_shb_ = 0;
    w_estb_ = r_estb_ = 0;
    w_attb_.clear();
    estimate_batcher_.reset();
    attitude_batcher_.reset();
    stat_type_ = est_type_ = nullptr;
    w_att_.clear();
    w_ses_.clear();
    std::lock_guard l(readers_mu_);
    r_att_.clear();
    r_ses_.clear();
    r_attb_.clear();
  }

 private:
  static bool fail(std::string* why, const char* what, dds_return_t rc) {
    if (why)
      *why = std::string("Cyclone DDS: ") + what + " failed: " +
             (rc == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? "not allowed by the DDS Security permissions"
                                                        : dds_strretcode(rc));
    return false;
  }

  /// `parent`: the participant (default partition) or a partitioned subscriber/publisher.
  dds_entity_t make_reader(dds_entity_t parent, dds_entity_t topic, int32_t depth, bool ignore_local = false) {
    Qos q;
    common_qos(q.q, o_, depth);
    if (ignore_local) dds_qset_ignorelocal(q.q, DDS_IGNORELOCAL_PARTICIPANT);
    dds_qset_resource_limits(q.q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
    return dds_create_reader(parent, topic, q.q, nullptr);
  }

  /// `max_instances` 0: writer_max_instances. `autodispose` false:
  /// unregistering an instance (release()) does not dispose it.
  dds_entity_t make_writer(dds_entity_t parent, dds_entity_t topic, int32_t depth, int32_t max_instances = 0,
                           bool autodispose = true) {
    if (max_instances <= 0) max_instances = o_.writer_max_instances;
    Qos q;
    common_qos(q.q, o_, depth);
    dds_qset_writer_data_lifecycle(q.q, autodispose);
    // Keep-last (common_qos), not keep-all, although Cyclone gives a keep-last
    // writer an index of `depth` slots per registered instance (8 kB per
    // vehicle at depth 1000; release() unregisters idle vehicles'): a
    // keep-all writer holds every sample a killed reader never
    // acknowledged until that reader's lease expires and blocks every write
    // once its cache is full (measured: a 2 s stall of all vehicles at a
    // hot-standby takeover; docs/PERFORMANCE.md).
    dds_qset_resource_limits(q.q, max_instances * depth, max_instances, depth);
    return dds_create_writer(parent, topic, q.q, nullptr);
  }

  /// Server: one EstimateBatch of `v` (answers of batch source `source`).
  bool write_estimate_batch(std::uint32_t source, const std::vector<EstimateMsg>& v) {
    const std::string id = sources_.name(source);
    if (id.empty() || v.empty()) return false;
    std::vector<terraloc_PositionEstimate> items(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) cyclone::to_idl(v[i], items[i]);
    terraloc_EstimateBatch b{};
    std::snprintf(b.source_id, sizeof b.source_id, "%s", id.c_str());
    b.batch_seq = estimate_batch_seq_.fetch_add(1, std::memory_order_relaxed);
    b.estimates._length = b.estimates._maximum = static_cast<uint32_t>(items.size());
    b.estimates._buffer = items.data();
    b.estimates._release = false;
    return count_batch_write(dds_write(w_estb_, &b) == DDS_RETCODE_OK, v.size());
  }

  /// Client: one AttitudeBatch of `v` under this connection's source id.
  bool write_attitude_batch(std::uint32_t region, const std::vector<SampleMsg>& v) {
    if (region >= w_attb_.size()) return false;
    std::vector<terraloc_AttitudeSample> items(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) cyclone::to_idl(v[i], items[i]);
    terraloc_AttitudeBatch b{};
    std::snprintf(b.source_id, sizeof b.source_id, "%s", o_.batch_source.c_str());
    b.batch_seq = attitude_batch_seq_.fetch_add(1, std::memory_order_relaxed);
    b.samples._length = b.samples._maximum = static_cast<uint32_t>(items.size());
    b.samples._buffer = items.data();
    b.samples._release = false;
    return count_batch_write(dds_write(w_attb_[region], &b) == DDS_RETCODE_OK, v.size());
  }

  /// Server: every AttitudeBatch available, split into samples tagged with
  /// their source, handed to the sample handler once per take.
  void drain_attitude_batches(dds_entity_t reader) {
    std::vector<void*> buf(o_.take_batch, nullptr);
    std::vector<dds_sample_info_t> info(o_.take_batch);
    std::vector<SampleMsg> samples;
    for (;;) {
      buf[0] = nullptr;
      const dds_return_t n =
          dds_take(reader, buf.data(), info.data(), buf.size(), static_cast<uint32_t>(buf.size()));
      if (n <= 0) break;
      samples.clear();
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto& b = *static_cast<const terraloc_AttitudeBatch*>(buf[i]);
        if (!accept_batch(b.source_id, b.samples._length, b.batch_seq)) continue;
        const std::uint32_t source = sources_.intern(b.source_id);
        for (uint32_t k = 0; k < b.samples._length; ++k) {
          samples.push_back(cyclone::from_idl(b.samples._buffer[k]));
          samples.back().source = source;
        }
      }
      dds_return_loan(reader, buf.data(), n);
      if (!samples.empty() && on_samples_) on_samples_(samples);
      if (static_cast<std::size_t>(n) < buf.size()) break;
    }
  }

  /// Client: the EstimateBatches addressed to this connection, as estimates.
  /// Hot-standby server: every other server's EstimateBatch (what it delivered).
  void drain_estimate_batches() {
    const bool client = o_.role == TransportRole::kClient;
    std::vector<void*> buf(o_.take_batch, nullptr);
    std::vector<dds_sample_info_t> info(o_.take_batch);
    std::vector<EstimateMsg> estimates;
    for (;;) {
      buf[0] = nullptr;
      const dds_return_t n =
          dds_take(r_estb_, buf.data(), info.data(), buf.size(), static_cast<uint32_t>(buf.size()));
      if (n <= 0) break;
      estimates.clear();
      for (dds_return_t i = 0; i < n; ++i) {
        if (!info[i].valid_data) continue;
        const auto& b = *static_cast<const terraloc_EstimateBatch*>(buf[i]);
        if (client && o_.batch_source != b.source_id) continue;  // another connection's answers
        if (client) count_batch_in(b.estimates._length);
        for (uint32_t k = 0; k < b.estimates._length; ++k) estimates.push_back(cyclone::from_idl(b.estimates._buffer[k]));
      }
      dds_return_loan(r_estb_, buf.data(), n);
      if (!estimates.empty() && on_estimates_) on_estimates_(estimates);
      if (static_cast<std::size_t>(n) < buf.size()) break;
    }
  }

  dds_entity_t partition_publisher(const std::string& partition) {
    Qos q;
    dds_qset_partition1(q.q, partition.c_str());
    return dds_create_publisher(pp_, q.q, nullptr);
  }

  /// Operator topics (status keep-last 1, commands/acks): reliable,
  /// transient-local, so what was written before the other side finished
  /// discovery is still delivered (cross-vendor first matches are
  /// asymmetric); the durability service depth is set explicitly.
  dds_entity_t make_durable_writer(dds_entity_t topic, int32_t depth) {
    Qos q;
    common_qos(q.q, o_, depth);
    dds_qset_durability(q.q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_durability_service(q.q, 0, DDS_HISTORY_KEEP_LAST, depth, o_.writer_max_instances * depth,
                                o_.writer_max_instances, depth);
    dds_qset_resource_limits(q.q, o_.writer_max_instances * depth, o_.writer_max_instances, depth);
    return dds_create_writer(pp_, topic, q.q, nullptr);
  }
  dds_entity_t make_durable_reader(dds_entity_t topic, int32_t depth) {
    Qos q;
    common_qos(q.q, o_, depth);
    dds_qset_durability(q.q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_resource_limits(q.q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
    return dds_create_reader(pp_, topic, q.q, nullptr);
  }

  /// The sertype the writers of `topic` (XCDR1 topic QoS) serialize with (the
  /// C API has no getter in 0.10): one `sample` written by a writer of the same
  /// QoS to a reader, both in a partition of their own, carries it; both are
  /// deleted again. Null if that fails (publish then uses dds_write). Not done
  /// with DDS Security (the permissions grant no probe partition).
  const ddsi_sertype* probe_type(dds_entity_t topic, const void* sample, bool transient_local) {
    Qos pq;
    const char* partition = "terraloc.internal.probe";
    dds_qset_partition1(pq.q, partition);
    const dds_entity_t pub = dds_create_publisher(pp_, pq.q, nullptr);
    const dds_entity_t sub = dds_create_subscriber(pp_, pq.q, nullptr);
    const ddsi_sertype* type = nullptr;
    if (pub > 0 && sub > 0) {
      Qos wq;
      common_qos(wq.q, o_, 1);
      if (transient_local) {
        dds_qset_durability(wq.q, DDS_DURABILITY_TRANSIENT_LOCAL);
        dds_qset_durability_service(wq.q, 0, DDS_HISTORY_KEEP_LAST, 1, 1, 1, 1);
      }
      const dds_entity_t w = dds_create_writer(pub, topic, wq.q, nullptr);
      const dds_entity_t r = dds_create_reader(sub, topic, wq.q, nullptr);
      if (w > 0 && r > 0 && dds_write(w, sample) == DDS_RETCODE_OK) {
        for (int i = 0; i < 50 && type == nullptr; ++i) {  // local delivery is immediate; bounded anyway
          ddsi_serdata* sd = nullptr;
          dds_sample_info_t info;
          if (dds_takecdr(r, &sd, 1, &info, DDS_ANY_STATE) == 1 && sd != nullptr) {
            type = sd->type;
            ddsi_serdata_unref(sd);
          } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
          }
        }
      }
    }
    if (pub > 0) dds_delete(pub);
    if (sub > 0) dds_delete(sub);
    return type;
  }

  /// Takes everything available from `reader` in loaned batches.
  template <typename Idl, typename Msg, typename Handler>
  void drain(dds_entity_t reader, Handler& handler) {
    std::vector<void*> buf(o_.take_batch, nullptr);
    std::vector<dds_sample_info_t> info(o_.take_batch);
    std::vector<Msg> batch;
    for (;;) {
      buf[0] = nullptr;  // request a loan
      const dds_return_t n =
          dds_take(reader, buf.data(), info.data(), buf.size(), static_cast<uint32_t>(buf.size()));
      if (n <= 0) break;
      batch.clear();
      for (dds_return_t i = 0; i < n; ++i)
        if (info[i].valid_data) batch.push_back(cyclone::from_idl(*static_cast<const Idl*>(buf[i])));
      dds_return_loan(reader, buf.data(), n);
      if (!batch.empty() && handler) handler(batch);
      if (static_cast<std::size_t>(n) < buf.size()) break;
    }
  }

  void receive_loop() {
    std::vector<dds_attach_t> triggered(8);
    while (running_) {
      const dds_return_t n = dds_waitset_wait(ws_, triggered.data(), triggered.size(), DDS_MSECS(500));
      if (!running_) break;
      if (n < 0) continue;
      if (n > 0 && o_.receive_coalesce.count() > 0) std::this_thread::sleep_for(o_.receive_coalesce);
      std::vector<dds_entity_t> ra, rs, rb;
      {
        std::lock_guard l(readers_mu_);
        ra = r_att_;
        rs = r_ses_;
        rb = r_attb_;
      }
      // Session control first so an open queued with samples is seen before them.
      for (dds_entity_t r : rs) drain<terraloc_SessionControl, ControlMsg>(r, on_controls_);
      // A hand-over before the samples it covers (the receiver buffers either way).
      if (r_ho_ > 0) drain<terraloc_SessionHandOver, HandOverMsg>(r_ho_, on_handovers_);
      for (dds_entity_t r : ra) drain<terraloc_AttitudeSample, SampleMsg>(r, on_samples_);
      for (dds_entity_t r : rb) drain_attitude_batches(r);
      if (r_shb_ > 0) drain<terraloc_ShardHeartbeat, ShardHeartbeatMsg>(r_shb_, on_shard_heartbeats_);
      if (r_hb_ > 0) drain<terraloc_ServerHeartbeat, HeartbeatMsg>(r_hb_, on_heartbeats_);
      if (r_est_ > 0) drain<terraloc_PositionEstimate, EstimateMsg>(r_est_, on_estimates_);
      if (r_estb_ > 0) drain_estimate_batches();
      if (r_cmd_ > 0) drain<terraloc_SessionCommand, CommandMsg>(r_cmd_, on_commands_);
      if (r_stat_ > 0) drain<terraloc_SessionStatus, SessionStatusMsg>(r_stat_, on_statuses_);
      if (r_ack_ > 0) drain<terraloc_CommandAck, CommandAck>(r_ack_, on_acks_);
    }
  }

  TransportOptions o_;
  dds_entity_t pp_ = 0, t_att_ = 0, t_est_ = 0, t_ses_ = 0, t_ho_ = 0, t_shb_ = 0;
  std::vector<dds_entity_t> w_att_, w_ses_;  ///< one per region (unsharded: one)
  std::mutex readers_mu_;
  std::vector<dds_entity_t> r_att_, r_ses_;  ///< guarded by readers_mu_ (add_regions appends)
  dds_entity_t w_est_ = 0, r_est_ = 0, w_ho_ = 0, r_ho_ = 0, w_shb_ = 0, r_shb_ = 0;
  dds_entity_t t_stat_ = 0, t_cmd_ = 0, t_ack_ = 0, t_hb_ = 0, w_hb_ = 0, r_hb_ = 0;
  dds_entity_t w_stat_ = 0, r_stat_ = 0, w_cmd_ = 0, r_cmd_ = 0, w_ack_ = 0, r_ack_ = 0;
  dds_entity_t ws_ = 0, wake_ = 0;
  // Fleet batches (o_.batch): topics, server reader/writer, client writer/reader.
  dds_entity_t t_attb_ = 0, t_estb_ = 0, w_estb_ = 0, r_estb_ = 0;
  std::vector<dds_entity_t> w_attb_;  ///< client: one per region (unsharded: one)
  std::vector<dds_entity_t> r_attb_;  ///< server: guarded by readers_mu_ (sharded: one per add_regions)
  SourceTable sources_;                                 ///< server: AttitudeBatch sources
  std::unique_ptr<EstimateBatcher> estimate_batcher_;   ///< server
  std::unique_ptr<AttitudeBatcher> attitude_batcher_;   ///< client
  std::atomic<std::uint64_t> estimate_batch_seq_{0};
  std::atomic<std::uint64_t> attitude_batch_seq_{0};
  bool domain_held_ = false;  ///< a DomainShare reference (lease_duration_s set)
  const ddsi_sertype* stat_type_ = nullptr;  ///< status writer's sertype (probe_type), owned by t_stat_
  const ddsi_sertype* est_type_ = nullptr;   ///< estimate writer's sertype, owned by t_est_
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace

std::unique_ptr<Transport> make_cyclone_transport(const TransportOptions& opts) {
  return std::make_unique<CycloneTransport>(opts);
}

}  // namespace terraloc::service
