// Fast DDS hooks of the endpoint core: the participant, the plan's topics,
// readers and writers with Fast DDS QoS; reader listeners only wake the
// receive thread, which takes loanable-sequence batches. And the three role
// endpoints over them.

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/builtin/data/ReaderProxyData.h>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/rtps/common/InstanceHandle.h>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <condition_variable>
#include <map>
#include <optional>
#include <mutex>
#include <set>
#include <thread>

#include "terraloc_fastdds/terralocPubSubTypes.h"
#include "wire/endpoint_core.hpp"
#include "wire/fastdds_convert.hpp"
#include "wire/fastdds_type_support.hpp"
#include "wire/vendor_endpoints.hpp"

namespace terraloc::wire {
namespace {

namespace fdds = eprosima::fastdds::dds;

/// Wakes the receive thread; never touches data (listener rule).
class WakeListener final : public fdds::DataReaderListener {
 public:
  explicit WakeListener(std::function<void()> wake) : wake_(std::move(wake)) {}
  void on_data_available(fdds::DataReader*) override { wake_(); }

 private:
  std::function<void()> wake_;
};

/// Which participants' readers each answer-partition writer has matched
/// (Fast DDS 2.9's get_matched_subscriptions is unsupported): bookkeeping only.
class MatchListener final : public fdds::DataWriterListener {
 public:
  void on_publication_matched(fdds::DataWriter* w, const fdds::PublicationMatchedStatus& st) override {
    const auto guid = eprosima::fastrtps::rtps::iHandle2GUID(st.last_subscription_handle);
    GuidPrefix p;
    std::copy(std::begin(guid.guidPrefix.value), std::end(guid.guidPrefix.value), p.begin());
    std::lock_guard l(mu_);
    if (st.current_count_change > 0)
      matched_[w].insert(p);
    else if (st.current_count_change < 0)
      matched_[w].erase(p);
  }
  void forget(fdds::DataWriter* w) {
    std::lock_guard l(mu_);
    matches_erase(w);
  }
  bool reaches(fdds::DataWriter* w, const GuidPrefix& p) const {
    std::lock_guard l(mu_);
    const auto it = matched_.find(w);
    return it != matched_.end() && it->second.count(p) > 0;
  }

 private:
  void matches_erase(fdds::DataWriter* w) { matched_.erase(w); }
  mutable std::mutex mu_;
  std::map<fdds::DataWriter*, std::set<GuidPrefix>> matched_;
};

/// Which remote participants have a reader in their own answer partition
/// (from discovery: Fast DDS 2.9 cannot list a writer's matched readers):
/// a participant whose readers are known and none reads it does not route.
class ReaderPartitions final : public fdds::DomainParticipantListener {
 public:
  void on_subscriber_discovery(fdds::DomainParticipant*, eprosima::fastrtps::rtps::ReaderDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ReaderDiscoveryInfo::DISCOVERY_STATUS;
    GuidPrefix p;
    const auto& g = info.info.guid().guidPrefix.value;
    std::copy(std::begin(g), std::end(g), p.begin());
    const std::string own = answer_partition(p);
    bool reads = false;
    for (const std::string& n : info.info.m_qos.m_partition.names()) reads = reads || n == own;
    const auto key = info.info.guid();
    std::lock_guard l(mu_);
    if (info.status == Status::REMOVED_READER) {
      readers_.erase(key);
    } else {
      readers_[key] = {p, reads};
    }
  }
  /// Empty: no reader of `p` known; else whether one reads its answer partition.
  std::optional<bool> reads_own(const GuidPrefix& p) const {
    std::lock_guard l(mu_);
    std::optional<bool> r;
    for (const auto& [g, e] : readers_)
      if (e.first == p) r = r.value_or(false) || e.second;
    return r;
  }

 private:
  mutable std::mutex mu_;
  std::map<eprosima::fastrtps::rtps::GUID_t, std::pair<GuidPrefix, bool>> readers_;
};

template <typename QosT>
void common_qos(QosT& q, const TransportOptions& o, int32_t depth) {
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.reliability().max_blocking_time =
      eprosima::fastrtps::Duration_t(static_cast<double>(o.max_blocking.count()) / 1e3);
  q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  q.history().depth = depth;
  q.data_sharing().off();  // same behaviour same-host and cross-host
}

/// Fast DDS's part of the endpoints (EndpointCore's hook type).
class FastDdsHooks {
 public:
  using Reader = fdds::DataReader*;
  using Writer = fdds::DataWriter*;
  using AttitudeSample = ::terraloc::AttitudeSample;
  using PositionEstimate = ::terraloc::PositionEstimate;
  using SessionControl = ::terraloc::SessionControl;
  using SessionStatus = ::terraloc::SessionStatus;
  using SessionCommand = ::terraloc::SessionCommand;
  using CommandAck = ::terraloc::CommandAck;
  using ServerHeartbeat = ::terraloc::ServerHeartbeat;
  using SessionHandOver = ::terraloc::SessionHandOver;
  using ShardHeartbeat = ::terraloc::ShardHeartbeat;
  using AttitudeBatch = ::terraloc::AttitudeBatch;
  using EstimateBatch = ::terraloc::EstimateBatch;

  explicit FastDdsHooks(const TransportOptions& o) : o_(o), listener_([this] { wake(); }) {}
  ~FastDdsHooks() { close(); }
  FastDdsHooks(const FastDdsHooks&) = delete;
  FastDdsHooks& operator=(const FastDdsHooks&) = delete;

  template <typename Idl>
  static auto convert(const Idl& s) {
    return fastdds::from_idl(s);
  }
  template <typename Batch>
  static BatchHeader header(const Batch& b) {
    return fastdds::header(b);
  }
  template <typename Batch, typename Msg>
  static void append(const Batch& b, std::vector<Msg>& out) {
    fastdds::append(b, out);
  }

  Status open() {
    auto* f = fdds::DomainParticipantFactory::get_instance();
    f->load_profiles();  // the XML default profile (FASTRTPS_DEFAULT_PROFILES_FILE) under the properties
    fdds::DomainParticipantQos pq;
    f->get_default_participant_qos(pq);
    for (const auto& [name, value] : security_properties(o_.vendor, o_.security))
      pq.properties().properties().emplace_back(name, value);
    if (o_.lease_duration_s > 0) {
      auto& d = pq.wire_protocol().builtin.discovery_config;
      d.leaseDuration = eprosima::fastrtps::Duration_t(o_.lease_duration_s);
      d.leaseDuration_announcementperiod = eprosima::fastrtps::Duration_t(o_.lease_duration_s / 4);
    }
    // The listener only for discovery (no entity status reaches it).
    pp_ = f->create_participant(o_.domain, pq, &partitions_, fdds::StatusMask::none());
    if (pp_ == nullptr)
      return fail(o_.security.enabled()
                      ? "create_participant (secured: see the DDS log above for the rejected document)"
                      : "create_participant");
    own_ = pp_->guid().guidPrefix;
    pub_ = pp_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub_ = pp_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!pub_ || !sub_) return fail("create_publisher/subscriber");
    return Status::Ok();
  }

  Status create_topic(TopicId t) {
    fdds::TypeSupport ts = type_support(t);
    if (ts.register_type(pp_) != ReturnOk()) return fail("register_type");
    fdds::Topic* topic = pp_->create_topic(topic_info(t).name, ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!topic) return fail("create_topic");
    topics_[static_cast<std::size_t>(t)] = topic;
    return Status::Ok();
  }

  Result<Writer> make_writer(const PlanRow& row, const std::string* partition) {
    fdds::Publisher* pub = partition ? publisher(*partition) : pub_;
    if (!pub) return fail("create_publisher");
    const int32_t depth = depth_of(row.qos.depth, o_);
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    common_qos(q, o_, depth);
    const int32_t instances = row.qos.max_instances > 0 ? row.qos.max_instances : o_.writer_max_instances;
    // Payloads of their own size, not the type's maximum: batches (~150 kB
    // maximum) and the kept sample of every instance of a transient-local
    // writer (preallocated: 422 B per SessionStatus).
    if (topic_info(row.topic).large || row.qos.transient_local)
      q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    if (row.qos.transient_local) q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    // Finite and consistent on writers (-1 made every write fail).
    q.resource_limits().max_samples = instances * depth;
    q.resource_limits().max_instances = instances;
    q.resource_limits().max_samples_per_instance = depth;
    q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    // Fast's default heartbeat period is 3 s: at 100 Hz a keep-last writer
    // would hold 300 unacknowledged samples per vehicle. 100 ms as Cyclone.
    q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000u);
    // Answer-partition writers tell which participants they reach (writer_reaches).
    const bool routed = partition != nullptr && partition->rfind("terraloc.answers.", 0) == 0;
    fdds::DataWriter* w = routed ? pub->create_datawriter(topic(row.topic), q, &matches_,
                                                          fdds::StatusMask::publication_matched())
                                 : pub->create_datawriter(topic(row.topic), q, nullptr);
    if (!w) return fail(rw_failure());
    std::lock_guard l(writers_mu_);
    writers_.push_back(w);
    return w;
  }

  Result<Reader> make_reader(const PlanRow& row, const std::vector<std::string>* partitions) {
    fdds::Subscriber* sub = sub_;
    if (partitions != nullptr) {
      fdds::SubscriberQos sq = fdds::SUBSCRIBER_QOS_DEFAULT;
      for (const auto& p : *partitions) sq.partition().push_back(p.c_str());
      sub = pp_->create_subscriber(sq);
      if (!sub) return fail("create_subscriber (partitions)");
    }
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    common_qos(q, o_, depth_of(row.qos.depth, o_));
    if (row.qos.transient_local) q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    if (topic_info(row.topic).large)
      q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    // Unlimited on readers: the default max_instances = 10 starves a fleet.
    q.resource_limits().max_samples = -1;
    q.resource_limits().max_instances = -1;
    q.resource_limits().max_samples_per_instance = -1;
    // Fast DDS 2.9 has no ignore-local: the core skips this participant's own
    // samples of PlanRow::others_only readers (take() tells them apart).
    fdds::DataReader* r =
        sub->create_datareader(topic(row.topic), q, &listener_, fdds::StatusMask::data_available());
    if (!r) return fail(rw_failure());
    return r;
  }

  /// visit(sample, written by this participant, the writing participant's GUID prefix).
  template <typename Idl, typename F>
  std::size_t take(Reader reader, std::size_t max, bool /*want_writer: always at hand*/, F&& visit) {
    fdds::LoanableSequence<Idl> data;
    fdds::SampleInfoSeq infos;
    if (reader->take(data, infos, static_cast<int32_t>(max)) != ReturnOk()) return 0;
    const auto n = data.length();
    GuidPrefix from;
    for (decltype(data.length()) i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto& prefix = infos[i].sample_identity.writer_guid().guidPrefix;
      std::copy(std::begin(prefix.value), std::end(prefix.value), from.begin());
      visit(data[i], prefix == own_, from);
    }
    reader->return_loan(data, infos);
    return static_cast<std::size_t>(n);
  }

  /// An answer-partition writer or reader no longer needed (a reader's own
  /// subscriber with it: make_reader made one per partition list).
  void delete_writer(Writer w) {
    {
      std::lock_guard l(writers_mu_);
      writers_.erase(std::remove(writers_.begin(), writers_.end(), w), writers_.end());
    }
    std::size_t removed = 0;
    w->clear_history(&removed);  // see close(): no deletion with unacknowledged samples queued
    matches_.forget(w);
    auto* pub = const_cast<fdds::Publisher*>(w->get_publisher());
    pub->delete_datawriter(w);
    if (pub != pub_ && !pub->has_datawriters()) {  // its partition's publisher, now empty
      for (auto it = publishers_.begin(); it != publishers_.end(); ++it)
        if (it->second == pub) {
          publishers_.erase(it);
          break;
        }
      pp_->delete_publisher(pub);
    }
  }
  void delete_reader(Reader r) {
    fdds::Subscriber* sub = const_cast<fdds::Subscriber*>(r->get_subscriber());
    sub->delete_datareader(r);
    if (sub != sub_) pp_->delete_subscriber(sub);
  }

  GuidPrefix own_prefix() const {
    GuidPrefix p;
    std::copy(std::begin(own_.value), std::end(own_.value), p.begin());
    return p;
  }
  /// True once `w` (an answer-partition writer) has matched a reader of participant `p`.
  bool writer_reaches(Writer w, const GuidPrefix& p) const { return matches_.reaches(w, p); }
  std::optional<bool> reads_own_partition(Writer, const GuidPrefix& p) const { return partitions_.reads_own(p); }

  template <typename Idl, typename Msg>
  bool write(Writer w, const Msg& m, bool) {
    Idl s;
    fastdds::to_idl(m, s);
    return w->write(&s);
  }

  bool write_batch(Writer w, const std::string& source, std::uint64_t seq, const std::vector<SampleMsg>& v) {
    ::terraloc::AttitudeBatch b;
    b.source_id(source);
    b.batch_seq(seq);
    b.samples().resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) fastdds::to_idl(v[i], b.samples()[i]);
    return w->write(&b);
  }
  bool write_batch(Writer w, const std::string& source, std::uint64_t seq,
                   const std::vector<EstimateMsg>& v) {
    ::terraloc::EstimateBatch b;
    b.source_id(source);
    b.batch_seq(seq);
    b.estimates().resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) fastdds::to_idl(v[i], b.estimates()[i]);
    return w->write(&b);
  }

  /// Not released (false): measured with Fast DDS 2.9 (20,000 idle sessions,
  /// docs/PERFORMANCE.md), unregistering right after the open freed nothing
  /// and cost 0.6-1.1 kB more per session.
  bool unregister(Writer, const std::string&) { return false; }

  void flush(Writer) {}  // writes are synchronous

  bool writer_matched(Writer w) const {
    fdds::PublicationMatchedStatus st;
    return w->get_publication_matched_status(st) == ReturnOk() && st.current_count > 0;
  }
  bool reader_matched(Reader r) const {
    fdds::SubscriptionMatchedStatus st;
    return r->get_subscription_matched_status(st) == ReturnOk() && st.current_count > 0;
  }

  bool wait() {
    std::unique_lock l(mu_);
    const bool woken = cv_.wait_for(l, std::chrono::milliseconds(200), [&] { return pending_; });
    pending_ = false;
    return woken;
  }
  void wake() {
    {
      std::lock_guard l(mu_);
      pending_ = true;
    }
    cv_.notify_one();
  }

  void close() {
    if (pp_) {
      // Empty every writer's history first: Fast DDS 2.9 can deadlock deleting
      // a reliable writer whose history still holds unacknowledged samples
      // (a killed reader, e.g. a primary server after kill -9) while its
      // heartbeat event runs (eProsima/Fast-DDS#4076, fixed after 2.9).
      std::lock_guard l(writers_mu_);
      for (fdds::DataWriter* w : writers_) {
        std::size_t removed = 0;
        w->clear_history(&removed);
      }
      pp_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(pp_);
      pp_ = nullptr;
    }
    pub_ = nullptr;
    sub_ = nullptr;
    topics_.fill(nullptr);
    publishers_.clear();
    std::lock_guard l(writers_mu_);
    writers_.clear();
  }

 private:
  static eprosima::fastrtps::types::ReturnCode_t ReturnOk() {
    return eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  static Error fail(const char* what) { return Error{std::string("Fast DDS: ") + what + " failed"}; }
  const char* rw_failure() const {
    return o_.security.enabled() ? "create reader/writer (not allowed by the permissions?)"
                                 : "create reader/writer";
  }

  static fdds::TypeSupport type_support(TopicId t) {
    using fastdds::SafeTypeSupport;
    switch (t) {
      case TopicId::kAttitude:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::AttitudeSamplePubSubType>());
      case TopicId::kEstimate:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::PositionEstimatePubSubType>());
      case TopicId::kSession:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::SessionControlPubSubType>());
      case TopicId::kStatus:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::SessionStatusPubSubType>());
      case TopicId::kCommand:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::SessionCommandPubSubType>());
      case TopicId::kAck:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::CommandAckPubSubType>());
      case TopicId::kHeartbeat:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::ServerHeartbeatPubSubType>());
      case TopicId::kHandOver:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::SessionHandOverPubSubType>());
      case TopicId::kShardHeartbeat:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::ShardHeartbeatPubSubType>());
      case TopicId::kAttitudeBatch:
        return fdds::TypeSupport(new SafeTypeSupport<::terraloc::AttitudeBatchPubSubType>());
      case TopicId::kEstimateBatch:
      case TopicId::kCount:
        break;
    }
    return fdds::TypeSupport(new SafeTypeSupport<::terraloc::EstimateBatchPubSubType>());
  }

  fdds::Topic* topic(TopicId t) const { return topics_[static_cast<std::size_t>(t)]; }

  /// One publisher per partition (a region's writers share it).
  fdds::Publisher* publisher(const std::string& partition) {
    auto it = publishers_.find(partition);
    if (it != publishers_.end()) return it->second;
    fdds::PublisherQos pq = fdds::PUBLISHER_QOS_DEFAULT;
    pq.partition().push_back(partition.c_str());
    fdds::Publisher* pub = pp_->create_publisher(pq);
    if (pub) publishers_[partition] = pub;
    return pub;
  }

  const TransportOptions& o_;
  WakeListener listener_;
  fdds::DomainParticipant* pp_ = nullptr;
  eprosima::fastrtps::rtps::GuidPrefix_t own_;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
  std::array<fdds::Topic*, kTopicCount> topics_{};
  std::map<std::string, fdds::Publisher*> publishers_;
  MatchListener matches_;                   ///< answer-partition writers' matched participants
  ReaderPartitions partitions_;             ///< remote readers' answer partitions (discovery)
  std::mutex writers_mu_;                   ///< writers are also made at run time (answer routing)
  std::vector<fdds::DataWriter*> writers_;  ///< every writer (close() empties their histories)
  std::mutex mu_;
  std::condition_variable cv_;
  bool pending_ = false;
};

}  // namespace

std::unique_ptr<ServerEndpoint> make_fastdds_server(const TransportOptions& o) {
  return std::make_unique<ServerEndpointOf<FastDdsHooks>>(o);
}
std::unique_ptr<VehicleEndpoint> make_fastdds_vehicle(const TransportOptions& o) {
  return std::make_unique<VehicleEndpointOf<FastDdsHooks>>(o);
}
std::unique_ptr<OperatorEndpoint> make_fastdds_operator(const TransportOptions& o) {
  return std::make_unique<OperatorEndpointOf<FastDdsHooks>>(o);
}

}  // namespace terraloc::wire
