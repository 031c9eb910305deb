// Cyclone DDS (C API) hooks of the endpoint core: the participant, the plan's
// topics, readers and writers with Cyclone QoS, loaned takes, a WaitSet for
// the receive thread; and the three role endpoints over them.

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <unordered_map>
#include <vector>
#include <thread>

#include "wire/cyclone_convert.hpp"
#include "wire/endpoint_core.hpp"
#include "wire/security.hpp"
#include "wire/vendor_endpoints.hpp"

namespace terraloc::wire {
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

/// Cyclone's part of the endpoints (EndpointCore's hook type).
class CycloneHooks {
 public:
  using Reader = dds_entity_t;
  using Writer = dds_entity_t;
  using AttitudeSample = terraloc_AttitudeSample;
  using PositionEstimate = terraloc_PositionEstimate;
  using SessionControl = terraloc_SessionControl;
  using SessionStatus = terraloc_SessionStatus;
  using SessionCommand = terraloc_SessionCommand;
  using CommandAck = terraloc_CommandAck;
  using ServerHeartbeat = terraloc_ServerHeartbeat;
  using SessionHandOver = terraloc_SessionHandOver;
  using ShardHeartbeat = terraloc_ShardHeartbeat;
  using AttitudeBatch = terraloc_AttitudeBatch;
  using EstimateBatch = terraloc_EstimateBatch;

  explicit CycloneHooks(const TransportOptions& o) : o_(o) {}
  ~CycloneHooks() { close(); }
  CycloneHooks(const CycloneHooks&) = delete;
  CycloneHooks& operator=(const CycloneHooks&) = delete;

  template <typename Idl>
  static auto convert(const Idl& s) {
    return cyclone::from_idl(s);
  }
  template <typename Batch>
  static BatchHeader header(const Batch& b) {
    return cyclone::header(b);
  }
  template <typename Batch, typename Msg>
  static void append(const Batch& b, std::vector<Msg>& out) {
    cyclone::append(b, out);
  }

  Status open() {
    if (o_.lease_duration_s > 0) {
      // The lease is domain configuration in Cyclone: the environment's file(s) plus a fragment.
      const char* env = std::getenv("CYCLONEDDS_URI");
      std::string cfg = env && *env ? std::string(env) + "," : std::string();
      cfg += "<CycloneDDS><Domain id=\"any\"><Discovery><LeaseDuration>" +
             std::to_string(static_cast<long long>(o_.lease_duration_s * 1000)) +
             "ms</LeaseDuration></Discovery></Domain></CycloneDDS>";
      const dds_return_t rc = DomainShare::acquire(o_.domain, cfg);
      if (rc < 0) return fail("dds_create_domain (lease_duration_s)", rc);
      domain_held_ = true;
    }
    Qos pq;
    for (const auto& [name, value] : security_properties(o_.vendor, o_.security))
      dds_qset_prop(pq.q, name.c_str(), value.c_str());
    pp_ = dds_create_participant(o_.domain, pq.q, nullptr);
    if (pp_ < 0) {
      const dds_return_t rc = pp_;
      pp_ = 0;
      return fail(o_.security.enabled()
                      ? "dds_create_participant (secured: see the DDS log above for the rejected document)"
                      : "dds_create_participant",
                  rc);
    }
    ws_ = dds_create_waitset(pp_);
    wake_ = dds_create_guardcondition(pp_);
    dds_waitset_attach(ws_, wake_, 0);
    return Status::Ok();
  }

  Status create_topic(TopicId t) {
    // Every XCDR1 writer of these topics shares its sertype (write_compact, probe_type).
    const bool xcdr1_topic = t == TopicId::kEstimate || t == TopicId::kStatus ||
                             t == TopicId::kAttitudeBatch || t == TopicId::kEstimateBatch;
    Qos xcdr1;
    dds_data_representation_id_t rep = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(xcdr1.q, 1, &rep);
    const dds_entity_t topic =
        dds_create_topic(pp_, descriptor(t), topic_info(t).name, xcdr1_topic ? xcdr1.q : nullptr, nullptr);
    if (topic < 0) return fail("dds_create_topic", topic);
    topics_[static_cast<std::size_t>(t)] = topic;
    return Status::Ok();
  }

  Result<Writer> make_writer(const PlanRow& row, const std::string* partition) {
    dds_entity_t parent = pp_;
    if (partition != nullptr) {
      parent = publisher(*partition);
      if (parent < 0) return fail("dds_create_publisher (partition)", parent);
    }
    const int32_t depth = depth_of(row.qos.depth, o_);
    const int32_t max_instances = row.qos.max_instances > 0 ? row.qos.max_instances : o_.writer_max_instances;
    Qos q;
    common_qos(q.q, o_, depth);
    if (row.qos.transient_local) {
      dds_qset_durability(q.q, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_durability_service(q.q, 0, DDS_HISTORY_KEEP_LAST, depth, max_instances * depth, max_instances,
                                  depth);
    } else {
      dds_qset_writer_data_lifecycle(q.q, row.qos.autodispose);
    }
    // Keep-last (common_qos), not keep-all, although Cyclone gives a keep-last
    // writer an index of `depth` slots per registered instance (8 kB per
    // vehicle at depth 1000; release() unregisters idle vehicles'): a
    // keep-all writer holds every sample a killed reader never
    // acknowledged until that reader's lease expires and blocks every write
    // once its cache is full (measured: a 2 s stall of all vehicles at a
    // hot-standby takeover; docs/PERFORMANCE.md).
    dds_qset_resource_limits(q.q, max_instances * depth, max_instances, depth);
    const dds_entity_t w = dds_create_writer(parent, topic(row.topic), q.q, nullptr);
    if (w < 0) return fail("create writer", w);
    // Right-sized status and estimate samples (write_compact): the writers'
    // sertype, found by a probe once per topic (not with DDS Security: the
    // permissions grant no probe partition).
    if (!o_.security.enabled() && o_.role == TransportRole::kServer &&
        (row.topic == TopicId::kStatus || row.topic == TopicId::kEstimate)) {
      const ddsi_sertype*& type = probed_[static_cast<std::size_t>(row.topic)];
      if (type == nullptr) {
        if (row.topic == TopicId::kStatus) {
          const terraloc_SessionStatus status{};  // bounded strings are char arrays: empty
          type = probe_type(topic(row.topic), &status, true);
        } else {
          const terraloc_PositionEstimate estimate{};
          type = probe_type(topic(row.topic), &estimate, false);
        }
      }
      std::unique_lock l(compact_mu_);
      compact_[w] = type;
    }
    return w;
  }

  Result<Reader> make_reader(const PlanRow& row, const std::vector<std::string>* partitions) {
    dds_entity_t parent = pp_;
    if (partitions != nullptr) {
      std::vector<const char*> ps;
      for (const auto& n : *partitions) ps.push_back(n.c_str());
      Qos sq;
      dds_qset_partition(sq.q, static_cast<uint32_t>(ps.size()), ps.data());
      parent = dds_create_subscriber(pp_, sq.q, nullptr);
      if (parent < 0) return fail("dds_create_subscriber", parent);
    }
    Qos q;
    common_qos(q.q, o_, depth_of(row.qos.depth, o_));
    if (row.qos.transient_local) dds_qset_durability(q.q, DDS_DURABILITY_TRANSIENT_LOCAL);
    if (row.qos.others_only) dds_qset_ignorelocal(q.q, DDS_IGNORELOCAL_PARTICIPANT);
    dds_qset_resource_limits(q.q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
    const dds_entity_t r = dds_create_reader(parent, topic(row.topic), q.q, nullptr);
    if (r < 0) return fail("create reader", r);
    dds_waitset_attach(ws_, dds_create_readcondition(r, DDS_ANY_STATE), r);
    return r;
  }

  /// Takes up to `max` loaned samples (receive thread only): visit(sample,
  /// false, the writing participant's GUID prefix — looked up only with
  /// `want_writer`, zero otherwise).
  template <typename Idl, typename F>
  std::size_t take(Reader reader, std::size_t max, bool want_writer, F&& visit) {
    buf_.assign(max, nullptr);  // null: request a loan
    info_.resize(max);
    const dds_return_t n = dds_take(reader, buf_.data(), info_.data(), max, static_cast<uint32_t>(max));
    if (n <= 0) return 0;
    // Ignore-local readers (PlanRow::others_only) never see their own samples.
    static const GuidPrefix kNone{};
    for (dds_return_t i = 0; i < n; ++i)
      if (info_[i].valid_data)
        visit(*static_cast<const Idl*>(buf_[i]), false,
              want_writer ? writer_of(reader, info_[i].publication_handle) : kNone);
    dds_return_loan(reader, buf_.data(), n);
    return static_cast<std::size_t>(n);
  }

  /// An answer-partition writer or reader no longer needed (and its own
  /// subscriber: make_reader made one per partition list).
  void delete_writer(Writer w) {
    {
      std::unique_lock l(compact_mu_);
      compact_.erase(w);
    }
    const dds_entity_t pub = dds_get_parent(w);
    dds_delete(w);
    if (pub > 0 && pub != pp_ && dds_get_children(pub, nullptr, 0) == 0) {  // its partition's publisher, now empty
      for (auto it = publishers_.begin(); it != publishers_.end(); ++it)
        if (it->second == pub) {
          publishers_.erase(it);
          break;
        }
      dds_delete(pub);
    }
  }
  void delete_reader(Reader r) {
    const dds_entity_t sub = dds_get_parent(r);
    dds_delete(r);
    if (sub > 0 && sub != pp_) dds_delete(sub);
  }

  GuidPrefix own_prefix() const {
    dds_guid_t g;
    GuidPrefix p{};
    if (dds_get_guid(pp_, &g) == DDS_RETCODE_OK) std::copy(g.v, g.v + 12, p.begin());
    return p;
  }

  /// True once `w` has matched a reader of participant `p` (its matched
  /// subscriptions' participant keys).
  bool writer_reaches(Writer w, const GuidPrefix& p) const {
    bool found = false;
    visit_matched_readers(w, p, [&](const dds_builtintopic_endpoint_t&) {
      found = true;
      return false;  // one is enough
    });
    return found;
  }

  /// Through `w` (a default-partition writer): empty when no reader of
  /// participant `p` is matched; else whether one reads p's answer partition.
  std::optional<bool> reads_own_partition(Writer w, const GuidPrefix& p) const {
    const std::string own = answer_partition(p);
    std::optional<bool> r;
    visit_matched_readers(w, p, [&](const dds_builtintopic_endpoint_t& ep) {
      bool reads = false;
      uint32_t np = 0;
      char** ps = nullptr;
      if (ep.qos != nullptr && dds_qget_partition(ep.qos, &np, &ps)) {
        for (uint32_t k = 0; k < np; ++k) {
          reads = reads || own == ps[k];
          dds_free(ps[k]);
        }
        dds_free(ps);
      }
      r = r.value_or(false) || reads;
      return true;
    });
    return r;
  }

  /// visit(endpoint) for each reader of participant `p` that `w` has matched,
  /// until visit returns false.
  template <typename F>
  void visit_matched_readers(Writer w, const GuidPrefix& p, F&& visit) const {
    std::vector<dds_instance_handle_t> handles(256);
    dds_return_t n = dds_get_matched_subscriptions(w, handles.data(), handles.size());
    if (n > static_cast<dds_return_t>(handles.size())) {
      handles.resize(static_cast<std::size_t>(n) + 64);
      n = dds_get_matched_subscriptions(w, handles.data(), handles.size());
    }
    for (dds_return_t i = 0; i < std::min<dds_return_t>(n, static_cast<dds_return_t>(handles.size())); ++i) {
      dds_builtintopic_endpoint_t* ep = dds_get_matched_subscription_data(w, handles[i]);
      if (ep == nullptr) continue;
      const bool more = !std::equal(p.begin(), p.end(), ep->participant_key.v) || visit(*ep);
      dds_builtintopic_free_endpoint(ep);
      if (!more) return;
    }
  }

  /// Low-rate writers (`now`: session control, status, commands, heartbeats,
  /// hand-overs) send at once: with Cyclone's Internal/WriteBatch a write
  /// waits in its writer's queue until that writer is flushed, and only the
  /// high-rate writers are flushed per burst (flush()).
  template <typename Idl, typename Msg>
  bool write(Writer w, const Msg& m, bool now) {
    Idl s;
    cyclone::to_idl(m, s);
    const ddsi_sertype* type = nullptr;
    {
      std::shared_lock l(compact_mu_);  // answer-partition writers are added at run time
      const auto it = compact_.find(w);
      if (it != compact_.end()) type = it->second;
    }
    // Right-sized (~170 B instead of a 4 KiB buffer per answer held until acknowledged).
    const dds_return_t rc = type != nullptr ? write_compact(w, type, &s) : dds_write(w, &s);
    if (now) dds_write_flush(w);
    return rc == DDS_RETCODE_OK;
  }

  bool write_batch(Writer w, const std::string& source, std::uint64_t seq, const std::vector<SampleMsg>& v) {
    std::vector<terraloc_AttitudeSample> items(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) cyclone::to_idl(v[i], items[i]);
    terraloc_AttitudeBatch b{};
    std::snprintf(b.source_id, sizeof b.source_id, "%s", source.c_str());
    b.batch_seq = seq;
    b.samples._length = b.samples._maximum = static_cast<uint32_t>(items.size());
    b.samples._buffer = items.data();
    b.samples._release = false;
    return dds_write(w, &b) == DDS_RETCODE_OK;
  }
  bool write_batch(Writer w, const std::string& source, std::uint64_t seq,
                   const std::vector<EstimateMsg>& v) {
    std::vector<terraloc_PositionEstimate> items(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) cyclone::to_idl(v[i], items[i]);
    terraloc_EstimateBatch b{};
    std::snprintf(b.source_id, sizeof b.source_id, "%s", source.c_str());
    b.batch_seq = seq;
    b.estimates._length = b.estimates._maximum = static_cast<uint32_t>(items.size());
    b.estimates._buffer = items.data();
    b.estimates._release = false;
    return dds_write(w, &b) == DDS_RETCODE_OK;
  }

  /// Unregisters (dds_whc.c: drops the instance's index node and key map
  /// reference; unacknowledged samples stay until acknowledged).
  bool unregister(Writer w, const std::string& vehicle_id) {
    terraloc_PositionEstimate key{};
    EstimateMsg m;
    m.vehicle_id = vehicle_id;
    cyclone::to_idl(m, key);
    const dds_return_t rc = dds_unregister_instance(w, &key);
    return rc == DDS_RETCODE_OK || rc == DDS_RETCODE_PRECONDITION_NOT_MET;  // not registered: nothing held
  }

  void flush(Writer w) { dds_write_flush(w); }

  bool writer_matched(Writer w) const {
    dds_publication_matched_status_t st;
    return dds_get_publication_matched_status(w, &st) == DDS_RETCODE_OK && st.current_count > 0;
  }
  bool reader_matched(Reader r) const {
    dds_subscription_matched_status_t st;
    return dds_get_subscription_matched_status(r, &st) == DDS_RETCODE_OK && st.current_count > 0;
  }

  bool wait() {
    dds_attach_t triggered[8];
    return dds_waitset_wait(ws_, triggered, 8, DDS_MSECS(500)) > 0;
  }
  void wake() {
    if (wake_ > 0) dds_set_guardcondition(wake_, true);
  }

  void close() {
    if (pp_ > 0) dds_delete(pp_);  // deletes every contained entity
    pp_ = ws_ = wake_ = 0;
    topics_.fill(0);
    publishers_.clear();
    {
      std::unique_lock l(compact_mu_);
      compact_.clear();
    }
    probed_.fill(nullptr);
    writers_of_.clear();
    if (domain_held_) DomainShare::release(o_.domain);
    domain_held_ = false;
  }

 private:
  static Error fail(const char* what, dds_return_t rc) {
    return Error{std::string("Cyclone DDS: ") + what + " failed: " +
                 (rc == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY ? "not allowed by the DDS Security permissions"
                                                            : dds_strretcode(rc))};
  }

  static const dds_topic_descriptor_t* descriptor(TopicId t) {
    switch (t) {
      case TopicId::kAttitude:
        return &terraloc_AttitudeSample_desc;
      case TopicId::kEstimate:
        return &terraloc_PositionEstimate_desc;
      case TopicId::kSession:
        return &terraloc_SessionControl_desc;
      case TopicId::kStatus:
        return &terraloc_SessionStatus_desc;
      case TopicId::kCommand:
        return &terraloc_SessionCommand_desc;
      case TopicId::kAck:
        return &terraloc_CommandAck_desc;
      case TopicId::kHeartbeat:
        return &terraloc_ServerHeartbeat_desc;
      case TopicId::kHandOver:
        return &terraloc_SessionHandOver_desc;
      case TopicId::kShardHeartbeat:
        return &terraloc_ShardHeartbeat_desc;
      case TopicId::kAttitudeBatch:
        return &terraloc_AttitudeBatch_desc;
      case TopicId::kEstimateBatch:
        return &terraloc_EstimateBatch_desc;
      case TopicId::kCount:
        break;
    }
    return nullptr;
  }

  dds_entity_t topic(TopicId t) const { return topics_[static_cast<std::size_t>(t)]; }

  /// One publisher per partition (a region's writers share it).
  dds_entity_t publisher(const std::string& partition) {
    auto it = publishers_.find(partition);
    if (it != publishers_.end()) return it->second;
    Qos q;
    dds_qset_partition1(q.q, partition.c_str());
    const dds_entity_t pub = dds_create_publisher(pp_, q.q, nullptr);
    if (pub > 0) publishers_[partition] = pub;
    return pub;
  }

  /// The sertype the writers of `topic` (XCDR1 topic QoS) serialize with (the
  /// C API has no getter in 0.10): one `sample` written by a writer of the same
  /// QoS to a reader, both in a partition of their own, carries it; both are
  /// deleted again. Null if that fails (write then uses dds_write).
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

  const TransportOptions& o_;
  dds_entity_t pp_ = 0, ws_ = 0, wake_ = 0;
  std::array<dds_entity_t, kTopicCount> topics_{};
  std::map<std::string, dds_entity_t> publishers_;
  /// Writers that write right-sized serialized copies, with their sertype (owned by the topic).
  std::map<dds_entity_t, const ddsi_sertype*> compact_;
  mutable std::shared_mutex compact_mu_;
  std::array<const ddsi_sertype*, kTopicCount> probed_{};  ///< per topic, found once
  /// take(): the participant of each matched writer (receive thread only).
  std::unordered_map<dds_instance_handle_t, GuidPrefix> writers_of_;

  const GuidPrefix& writer_of(dds_entity_t reader, dds_instance_handle_t h) {
    auto it = writers_of_.find(h);
    if (it != writers_of_.end()) return it->second;
    static const GuidPrefix kUnknown{};  // unmatched meanwhile: not cached
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, h);
    if (ep == nullptr) return kUnknown;
    GuidPrefix p{};
    std::copy(ep->participant_key.v, ep->participant_key.v + 12, p.begin());
    dds_builtintopic_free_endpoint(ep);
    if (writers_of_.size() >= 65536) writers_of_.clear();  // bounded under participant churn
    return writers_of_.emplace(h, p).first->second;
  }
  bool domain_held_ = false;             ///< a DomainShare reference (lease_duration_s set)
  std::vector<void*> buf_;               ///< take(): loan pointers
  std::vector<dds_sample_info_t> info_;  ///< take(): sample infos
};

}  // namespace

std::unique_ptr<ServerEndpoint> make_cyclone_server(const TransportOptions& o) {
  return std::make_unique<ServerEndpointOf<CycloneHooks>>(o);
}
std::unique_ptr<VehicleEndpoint> make_cyclone_vehicle(const TransportOptions& o) {
  return std::make_unique<VehicleEndpointOf<CycloneHooks>>(o);
}
std::unique_ptr<OperatorEndpoint> make_cyclone_operator(const TransportOptions& o) {
  return std::make_unique<OperatorEndpointOf<CycloneHooks>>(o);
}

}  // namespace terraloc::wire
