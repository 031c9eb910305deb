// Fast DDS transport: participant, three topics, the role's readers and
// writers with explicit QoS; reader listeners only wake the receive thread,
// which takes loanable-sequence batches.
#include "dds/fastdds_transport.hpp"

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/subscriber/qos/SubscriberQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "dds/batching.hpp"
#include "dds/fastdds_convert.hpp"
#include "dds/fastdds_type_support.hpp"
#include "terraloc_fastdds/terralocPubSubTypes.h"

namespace terraloc::service {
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

class FastDdsTransport final : public Transport {
 public:
  explicit FastDdsTransport(TransportOptions o) : o_(o), listener_([this] { wake(); }) {}
  ~FastDdsTransport() override { stop(); }

  bool start(std::string* why) override {
    if (!o_.IsValid(why)) return false;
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
    pp_ = f->create_participant(o_.domain, pq);
    if (pp_ == nullptr)
      return fail(why, o_.security.enabled()
                           ? "create_participant (secured: see the DDS log above for the rejected document)"
                           : "create_participant");
    fdds::TypeSupport ta(new service::fastdds::SafeTypeSupport<::terraloc::AttitudeSamplePubSubType>());
    fdds::TypeSupport te(new service::fastdds::SafeTypeSupport<::terraloc::PositionEstimatePubSubType>());
    fdds::TypeSupport tc(new service::fastdds::SafeTypeSupport<::terraloc::SessionControlPubSubType>());
    fdds::TypeSupport tst(new service::fastdds::SafeTypeSupport<::terraloc::SessionStatusPubSubType>());
    fdds::TypeSupport tcm(new service::fastdds::SafeTypeSupport<::terraloc::SessionCommandPubSubType>());
    fdds::TypeSupport tak(new service::fastdds::SafeTypeSupport<::terraloc::CommandAckPubSubType>());
    fdds::TypeSupport thb(new service::fastdds::SafeTypeSupport<::terraloc::ServerHeartbeatPubSubType>());
    fdds::TypeSupport tho(new service::fastdds::SafeTypeSupport<::terraloc::SessionHandOverPubSubType>());
    fdds::TypeSupport tshb(new service::fastdds::SafeTypeSupport<::terraloc::ShardHeartbeatPubSubType>());
    fdds::TypeSupport tab(new service::fastdds::SafeTypeSupport<::terraloc::AttitudeBatchPubSubType>());
    fdds::TypeSupport teb(new service::fastdds::SafeTypeSupport<::terraloc::EstimateBatchPubSubType>());
    if (ta.register_type(pp_) != ReturnOk() || te.register_type(pp_) != ReturnOk() ||
        tc.register_type(pp_) != ReturnOk() || tst.register_type(pp_) != ReturnOk() ||
        tcm.register_type(pp_) != ReturnOk() || tak.register_type(pp_) != ReturnOk() ||
        thb.register_type(pp_) != ReturnOk() || tho.register_type(pp_) != ReturnOk() ||
        tshb.register_type(pp_) != ReturnOk())
      return fail(why, "register_type");
    // Only the role's topics (DDS Security permissions grant topics per role).
    if (o_.role != TransportRole::kClient) {
      t_stat_ = pp_->create_topic(kStatusTopic, tst.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      t_cmd_ = pp_->create_topic(kCommandTopic, tcm.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      t_ack_ = pp_->create_topic(kAckTopic, tak.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      if (!t_stat_ || !t_cmd_ || !t_ack_) return fail(why, "create_topic");
    }
    if (o_.role != TransportRole::kOperator) {
      t_att_ = pp_->create_topic(kAttitudeTopic, ta.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      t_est_ = pp_->create_topic(kEstimateTopic, te.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      t_ses_ = pp_->create_topic(kSessionTopic, tc.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
      if (!t_att_ || !t_est_ || !t_ses_) return fail(why, "create_topic");
      if (o_.batch) {
        if (tab.register_type(pp_) != ReturnOk() || teb.register_type(pp_) != ReturnOk())
          return fail(why, "register_type (batch)");
        t_attb_ = pp_->create_topic(kAttitudeBatchTopic, tab.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        t_estb_ = pp_->create_topic(kEstimateBatchTopic, teb.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        if (!t_attb_ || !t_estb_) return fail(why, "create_topic (batch)");
      }
    }
    pub_ = pp_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub_ = pp_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!pub_ || !sub_) return fail(why, "create_publisher/subscriber");
    const char* rw = o_.security.enabled() ? "create reader/writer (not allowed by the permissions?)"
                                           : "create reader/writer";
    const bool sharded = o_.regions > 0;
    if (o_.role == TransportRole::kServer) {
      if (!sharded) {
        std::lock_guard l(readers_mu_);
        r_att_.push_back(make_reader(sub_, t_att_, o_.history_depth));
        r_ses_.push_back(make_reader(sub_, t_ses_, o_.control_depth));
        if (!r_att_[0] || !r_ses_[0]) return fail(why, rw);
      } else {
        t_ho_ = pp_->create_topic(kHandOverTopic, tho.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        t_shb_ = pp_->create_topic(kShardHeartbeatTopic, tshb.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        if (!t_ho_ || !t_shb_) return fail(why, "create_topic");
        for (std::uint32_t r = 0; r < o_.regions; ++r) {
          fdds::Publisher* pub = partition_publisher(region_partition(r));
          w_att_.push_back(pub ? make_writer(pub, t_att_, o_.history_depth) : nullptr);
          if (!w_att_.back()) return fail(why, "create region writer");
        }
        if (!o_.subscribe_regions.empty() && !add_regions(o_.subscribe_regions, why)) return false;
        w_ho_ = make_writer(pub_, t_ho_, o_.control_depth);
        r_ho_ = make_reader(sub_, t_ho_, o_.control_depth);
        w_shb_ = make_writer(pub_, t_shb_, 1);
        r_shb_ = make_reader(sub_, t_shb_, 1);
        r_stat_ = make_reader(sub_, t_stat_, 1, true);  // last position of every session, for takeovers
        if (!w_ho_ || !r_ho_ || !w_shb_ || !r_shb_ || !r_stat_)
          return fail(why, "create hand-over/heartbeat reader/writer");
      }
      w_est_ = make_writer(pub_, t_est_, o_.estimate_writer_depth());
      if (o_.batch) {
        if (!sharded) {  // sharded: per region partition, add_regions()
          std::lock_guard l(readers_mu_);
          r_attb_.push_back(make_reader(sub_, t_attb_, o_.batch_depth, false, true));
          if (!r_attb_.back()) return fail(why, "create batch reader");
        }
        w_estb_ = make_writer(pub_, t_estb_, o_.batch_depth, false, kMaxBatchSources);
        if (!w_estb_) return fail(why, "create batch writer");
        estimate_batcher_ = std::make_unique<EstimateBatcher>(
            [this](std::uint32_t source, const std::vector<EstimateMsg>& v) { return write_estimate_batch(source, v); });
      }
      // Operator topics transient-local: see cyclone_transport.cpp.
      r_cmd_ = make_reader(sub_, t_cmd_, o_.control_depth, true);
      w_ack_ = make_writer(pub_, t_ack_, o_.control_depth, true);
      w_stat_ = make_writer(pub_, t_stat_, 1, true);
      if (!w_est_ || !r_cmd_ || !w_ack_ || !w_stat_) return fail(why, rw);
      if (o_.hot_standby) {
        // Fast DDS 2.9 has no ignore-local: drain() drops this participant's own samples.
        t_hb_ = pp_->create_topic(kHeartbeatTopic, thb.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
        if (!t_hb_) return fail(why, "create_topic");
        w_hb_ = make_writer(pub_, t_hb_, 1);
        r_hb_ = make_reader(sub_, t_hb_, 1);
        r_est_ = make_reader(sub_, t_est_, o_.history_depth);
        if (!w_hb_ || !r_hb_ || !r_est_) return fail(why, rw);
        if (o_.batch) {  // batched answers the active server delivered, too (own ones skipped in the drain)
          r_estb_ = make_reader(sub_, t_estb_, o_.batch_depth, false, true);
          if (!r_estb_) return fail(why, "create hot-standby batch reader");
        }
      }
    } else if (o_.role == TransportRole::kOperator) {
      w_cmd_ = make_writer(pub_, t_cmd_, o_.control_depth, true);
      r_ack_ = make_reader(sub_, t_ack_, o_.control_depth, true);
      r_stat_ = make_reader(sub_, t_stat_, 1, true);
      if (!w_cmd_ || !r_ack_ || !r_stat_) return fail(why, rw);
    } else {
      for (std::uint32_t r = 0; r < std::max<std::uint32_t>(o_.regions, 1); ++r) {
        fdds::Publisher* pub = sharded ? partition_publisher(region_partition(r)) : pub_;
        if (!pub) return fail(why, "create_publisher");
        w_att_.push_back(make_writer(pub, t_att_, o_.history_depth));
        w_ses_.push_back(make_writer(pub, t_ses_, o_.control_depth));
        if (!w_att_.back() || !w_ses_.back()) return fail(why, rw);
        if (o_.batch) {  // one AttitudeBatch writer per region, like the attitude writers
          w_attb_.push_back(make_writer(pub, t_attb_, o_.batch_depth, false, 1));
          if (!w_attb_.back()) return fail(why, "create batch writer");
        }
      }
      r_est_ = make_reader(sub_, t_est_, o_.history_depth);
      if (!r_est_) return fail(why, rw);
      if (o_.batch) {
        r_estb_ = make_reader(sub_, t_estb_, o_.batch_depth, false, true);
        if (!r_estb_) return fail(why, "create batch reader");
        attitude_batcher_ = std::make_unique<AttitudeBatcher>(
            w_attb_.size(),
            [this](std::uint32_t r, const std::vector<SampleMsg>& v) { return write_attitude_batch(r, v); });
      }
    }
    running_ = true;
    thread_ = std::thread([this] { receive_loop(); });
    return true;
  }

  bool publish(const EstimateMsg& m) override {
    if (!w_est_ || !fits_bounds(m)) return false;
    if (estimate_batcher_ && m.source != kNoBatchSource && m.kind == EstimateKind::kAnswer)
      return estimate_batcher_->append(m);
    ::terraloc::PositionEstimate s;
    fastdds::to_idl(m, s);
    return w_est_->write(&s);
  }
  /// Not released (false): measured with Fast DDS 2.9 (20,000 idle sessions,
  /// docs/PERFORMANCE.md), unregistering right after the open freed nothing
  /// and cost 0.6-1.1 kB more per session.
  bool release(const std::string&) override { return false; }
  bool publish(const SampleMsg& m) override { return publish_to(0, m); }
  bool publish(const ControlMsg& m) override { return publish_to(0, m); }
  bool publish_to(std::uint32_t region, const SampleMsg& m) override {
    const std::size_t i = o_.regions > 0 ? region : 0;
    if (i >= w_att_.size() || !fits_bounds(m)) return false;
    if (attitude_batcher_) return attitude_batcher_->append(static_cast<std::uint32_t>(i), m);
    ::terraloc::AttitudeSample s;
    fastdds::to_idl(m, s);
    return w_att_[i]->write(&s);
  }
  bool publish_to(std::uint32_t region, const ControlMsg& m) override {
    const std::size_t i = o_.regions > 0 ? region : 0;
    if (i >= w_ses_.size() || !fits_bounds(m)) return false;
    ::terraloc::SessionControl s;
    fastdds::to_idl(m, s);
    return w_ses_[i]->write(&s);
  }
  bool publish(const HandOverMsg& m) override {
    if (!w_ho_ || !fits_bounds(m)) return false;
    ::terraloc::SessionHandOver s;
    fastdds::to_idl(m, s);
    return w_ho_->write(&s);
  }
  bool publish(const ShardHeartbeatMsg& m) override {
    if (!w_shb_ || !fits_bounds(m)) return false;
    ::terraloc::ShardHeartbeat s;
    fastdds::to_idl(m, s);
    return w_shb_->write(&s);
  }

  bool add_regions(const std::vector<std::uint32_t>& regions, std::string* why) override {
    if (o_.role != TransportRole::kServer || o_.regions == 0 || regions.empty()) {
      if (why) *why = "add_regions needs a sharded server transport and at least one region";
      return false;
    }
    fdds::SubscriberQos sq = fdds::SUBSCRIBER_QOS_DEFAULT;
    for (std::uint32_t r : regions) {
      if (r >= o_.regions) {
        if (why) *why = "region " + std::to_string(r) + " is not below the region count";
        return false;
      }
      sq.partition().push_back(region_partition(r).c_str());
    }
    fdds::Subscriber* sub = pp_->create_subscriber(sq);
    if (!sub) return fail(why, "create_subscriber (partitions)");
    fdds::DataReader* ra = make_reader(sub, t_att_, o_.history_depth);
    fdds::DataReader* rs = make_reader(sub, t_ses_, o_.control_depth);
    if (!ra || !rs) return fail(why, "create region reader");
    fdds::DataReader* rb = t_attb_ ? make_reader(sub, t_attb_, o_.batch_depth, false, true) : nullptr;
    if (t_attb_ && !rb) return fail(why, "create region batch reader");
    std::lock_guard l(readers_mu_);
    r_att_.push_back(ra);
    r_ses_.push_back(rs);
    if (rb) r_attb_.push_back(rb);
    return true;
  }

  bool publish(const SessionStatusMsg& m) override {
    if (!w_stat_ || !fits_bounds(m)) return false;
    ::terraloc::SessionStatus s;
    fastdds::to_idl(m, s);
    return w_stat_->write(&s);
  }
  bool publish(const CommandMsg& m) override {
    if (!w_cmd_ || !fits_bounds(m)) return false;
    ::terraloc::SessionCommand s;
    fastdds::to_idl(m, s);
    return w_cmd_->write(&s);
  }
  bool publish(const CommandAck& m) override {
    if (!w_ack_ || !fits_bounds(m)) return false;
    ::terraloc::CommandAck s;
    fastdds::to_idl(m, s);
    return w_ack_->write(&s);
  }
  bool publish(const HeartbeatMsg& m) override {
    if (!w_hb_ || !fits_bounds(m)) return false;
    ::terraloc::ServerHeartbeat s;
    fastdds::to_idl(m, s);
    return w_hb_->write(&s);
  }

  void flush() override {
    if (estimate_batcher_) estimate_batcher_->flush();
    if (attitude_batcher_) attitude_batcher_->flush();
  }

  /// Operator entities count only for the operator role.
  bool all_matched() const override {
    std::vector<fdds::DataWriter*> ws{w_est_, w_cmd_};
    if (o_.role == TransportRole::kClient) {  // a server's region writers only forward
      ws.insert(ws.end(), w_att_.begin(), w_att_.end());
      ws.insert(ws.end(), w_ses_.begin(), w_ses_.end());
      ws.insert(ws.end(), w_attb_.begin(), w_attb_.end());
    }
    for (fdds::DataWriter* w : ws) {
      if (!w) continue;
      fdds::PublicationMatchedStatus st;
      if (w->get_publication_matched_status(st) != ReturnOk() || st.current_count == 0) return false;
    }
    for (fdds::DataReader* r : {r_est_, r_ack_, r_estb_}) {
      if (!r || (r != r_ack_ && o_.role == TransportRole::kServer)) continue;
      fdds::SubscriptionMatchedStatus st;
      if (r->get_subscription_matched_status(st) != ReturnOk() || st.current_count == 0) return false;
    }
    return true;
  }

  void stop() override {
    if (running_.exchange(false)) {
      wake();
      if (thread_.joinable()) thread_.join();
    }
    if (pp_) {
      // Empty every writer's history first: Fast DDS 2.9 can deadlock deleting
      // a reliable writer whose history still holds unacknowledged samples
      // (a killed reader, e.g. a primary server after kill -9) while its
      // heartbeat event runs (eProsima/Fast-DDS#4076, fixed after 2.9).
      std::vector<fdds::DataWriter*> all{w_est_, w_stat_, w_cmd_, w_ack_, w_hb_, w_ho_, w_shb_, w_estb_};
      all.insert(all.end(), w_attb_.begin(), w_attb_.end());
      all.insert(all.end(), w_att_.begin(), w_att_.end());
      all.insert(all.end(), w_ses_.begin(), w_ses_.end());
      for (fdds::DataWriter* w : all) {
        std::size_t removed = 0;
        if (w) w->clear_history(&removed);
      }
      pp_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(pp_);
      pp_ = nullptr;
    }
    w_est_ = nullptr;
    r_est_ = nullptr;
    w_estb_ = nullptr;
    r_estb_ = nullptr;
    w_attb_.clear();
    estimate_batcher_.reset();
    attitude_batcher_.reset();
    w_ho_ = w_shb_ = nullptr;
    r_ho_ = r_shb_ = nullptr;
    w_att_.clear();
    w_ses_.clear();
    {
      std::lock_guard l(readers_mu_);
      r_att_.clear();
      r_ses_.clear();
      r_attb_.clear();
    }
    w_stat_ = w_cmd_ = w_ack_ = nullptr;
    r_stat_ = r_cmd_ = r_ack_ = nullptr;
    w_hb_ = nullptr;
    r_hb_ = nullptr;
  }

 private:
  static eprosima::fastrtps::types::ReturnCode_t ReturnOk() {
    return eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  static bool fail(std::string* why, const char* what) {
    if (why) *why = std::string("Fast DDS: ") + what + " failed";
    return false;
  }

  /// `dynamic`: payloads of their own size, not the type's maximum (the
  /// batch types' maximum is ~150 kB; preallocated per sample that is wasted).
  fdds::DataReader* make_reader(fdds::Subscriber* sub, fdds::Topic* topic, int32_t depth,
                                bool transient_local = false, bool dynamic = false) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    common_qos(q, o_, depth);
    if (transient_local) q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    if (dynamic) q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    // Unlimited on readers: the default max_instances = 10 starves a fleet.
    q.resource_limits().max_samples = -1;
    q.resource_limits().max_instances = -1;
    q.resource_limits().max_samples_per_instance = -1;
    return sub->create_datareader(topic, q, &listener_, fdds::StatusMask::data_available());
  }

  fdds::Publisher* partition_publisher(const std::string& partition) {
    fdds::PublisherQos pq = fdds::PUBLISHER_QOS_DEFAULT;
    pq.partition().push_back(partition.c_str());
    return pp_->create_publisher(pq);
  }

  /// `max_instances` > 0: a batch writer (that many sources, payloads of their own size).
  fdds::DataWriter* make_writer(fdds::Publisher* pub, fdds::Topic* topic, int32_t depth,
                                bool transient_local = false, int32_t max_instances = 0) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    common_qos(q, o_, depth);
    const int32_t instances = max_instances > 0 ? max_instances : o_.writer_max_instances;
    if (max_instances > 0) q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    if (transient_local) {
      q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      // The kept sample of every instance in a payload of its own size, not
      // the type's maximum (preallocated: 422 B per SessionStatus).
      q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
    }
    // Finite and consistent on writers (-1 made every write fail).
    q.resource_limits().max_samples = instances * depth;
    q.resource_limits().max_instances = instances;
    q.resource_limits().max_samples_per_instance = depth;
    q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    // Fast's default heartbeat period is 3 s: at 100 Hz a keep-last writer
    // would hold 300 unacknowledged samples per vehicle. 100 ms as Cyclone.
    q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000u);
    return pub->create_datawriter(topic, q, nullptr);
  }

  /// Server: one EstimateBatch of `v` (answers of batch source `source`).
  bool write_estimate_batch(std::uint32_t source, const std::vector<EstimateMsg>& v) {
    const std::string id = sources_.name(source);
    if (id.empty() || v.empty()) return false;
    ::terraloc::EstimateBatch b;
    b.source_id(id);
    b.batch_seq(estimate_batch_seq_.fetch_add(1, std::memory_order_relaxed));
    b.estimates().resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) fastdds::to_idl(v[i], b.estimates()[i]);
    return count_batch_write(w_estb_->write(&b), v.size());
  }

  /// Client: one AttitudeBatch of `v` under this connection's source id.
  bool write_attitude_batch(std::uint32_t region, const std::vector<SampleMsg>& v) {
    if (region >= w_attb_.size()) return false;
    ::terraloc::AttitudeBatch b;
    b.source_id(o_.batch_source);
    b.batch_seq(attitude_batch_seq_.fetch_add(1, std::memory_order_relaxed));
    b.samples().resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) fastdds::to_idl(v[i], b.samples()[i]);
    return count_batch_write(w_attb_[region]->write(&b), v.size());
  }

  /// Server: every AttitudeBatch available, split into samples tagged with
  /// their source, handed to the sample handler once per take.
  void drain_attitude_batches(fdds::DataReader* reader) {
    std::vector<SampleMsg> samples;
    for (;;) {
      fdds::LoanableSequence<::terraloc::AttitudeBatch> data;
      fdds::SampleInfoSeq infos;
      if (reader->take(data, infos, static_cast<int32_t>(o_.take_batch)) != ReturnOk()) break;
      samples.clear();
      const auto n = data.length();
      for (decltype(data.length()) i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const ::terraloc::AttitudeBatch& b = data[i];
        const std::string source_id = b.source_id().to_string();
        const std::size_t count = b.samples().size();
        if (!accept_batch(source_id, count, b.batch_seq())) continue;
        const std::uint32_t source = sources_.intern(source_id);
        for (const auto& s : b.samples()) {
          samples.push_back(fastdds::from_idl(s));
          samples.back().source = source;
        }
      }
      reader->return_loan(data, infos);
      if (!samples.empty() && on_samples_) on_samples_(samples);
      if (static_cast<std::size_t>(n) < o_.take_batch) break;
    }
  }

  /// Client: the EstimateBatches addressed to this connection, as estimates.
  /// Hot-standby server: every other server's EstimateBatch (what it delivered).
  void drain_estimate_batches() {
    const bool client = o_.role == TransportRole::kClient;
    const auto own = pp_->guid().guidPrefix;
    std::vector<EstimateMsg> estimates;
    for (;;) {
      fdds::LoanableSequence<::terraloc::EstimateBatch> data;
      fdds::SampleInfoSeq infos;
      if (r_estb_->take(data, infos, static_cast<int32_t>(o_.take_batch)) != ReturnOk()) break;
      estimates.clear();
      const auto n = data.length();
      for (decltype(data.length()) i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const ::terraloc::EstimateBatch& b = data[i];
        if (client && b.source_id().to_string() != o_.batch_source) continue;  // another connection's answers
        if (!client && infos[i].sample_identity.writer_guid().guidPrefix == own) continue;  // our own answers
        if (client) count_batch_in(b.estimates().size());
        for (const auto& e : b.estimates()) estimates.push_back(fastdds::from_idl(e));
      }
      r_estb_->return_loan(data, infos);
      if (!estimates.empty() && on_estimates_) on_estimates_(estimates);
      if (static_cast<std::size_t>(n) < o_.take_batch) break;
    }
  }

  void wake() {
    {
      std::lock_guard l(mu_);
      pending_ = true;
    }
    cv_.notify_one();
  }

  template <typename Idl, typename Msg, typename Handler>
  void drain(fdds::DataReader* reader, Handler& handler, bool skip_own = false) {
    const auto own = pp_->guid().guidPrefix;
    std::vector<Msg> batch;
    for (;;) {
      fdds::LoanableSequence<Idl> data;
      fdds::SampleInfoSeq infos;
      if (reader->take(data, infos, static_cast<int32_t>(o_.take_batch)) != ReturnOk()) break;
      batch.clear();
      const auto n = data.length();
      for (decltype(data.length()) i = 0; i < n; ++i)
        if (infos[i].valid_data && !(skip_own && infos[i].sample_identity.writer_guid().guidPrefix == own))
          batch.push_back(fastdds::from_idl(data[i]));
      reader->return_loan(data, infos);
      if (!batch.empty() && handler) handler(batch);
      if (static_cast<std::size_t>(n) < o_.take_batch) break;
    }
  }

  void receive_loop() {
    while (running_) {
      {
        std::unique_lock l(mu_);
        cv_.wait_for(l, std::chrono::milliseconds(200), [&] { return pending_ || !running_; });
        pending_ = false;
      }
      if (!running_) break;
      if (o_.receive_coalesce.count() > 0) std::this_thread::sleep_for(o_.receive_coalesce);
      std::vector<fdds::DataReader*> ra, rs, rb;
      {
        std::lock_guard l(readers_mu_);
        ra = r_att_;
        rs = r_ses_;
        rb = r_attb_;
      }
      for (fdds::DataReader* r : rs) drain<::terraloc::SessionControl, ControlMsg>(r, on_controls_);
      if (r_ho_) drain<::terraloc::SessionHandOver, HandOverMsg>(r_ho_, on_handovers_);
      for (fdds::DataReader* r : ra) drain<::terraloc::AttitudeSample, SampleMsg>(r, on_samples_);
      for (fdds::DataReader* r : rb) drain_attitude_batches(r);
      if (r_shb_) drain<::terraloc::ShardHeartbeat, ShardHeartbeatMsg>(r_shb_, on_shard_heartbeats_);
      if (r_est_) drain<::terraloc::PositionEstimate, EstimateMsg>(r_est_, on_estimates_, true);
      if (r_estb_) drain_estimate_batches();
      if (r_cmd_) drain<::terraloc::SessionCommand, CommandMsg>(r_cmd_, on_commands_);
      if (r_stat_) drain<::terraloc::SessionStatus, SessionStatusMsg>(r_stat_, on_statuses_);
      if (r_ack_) drain<::terraloc::CommandAck, CommandAck>(r_ack_, on_acks_);
      if (r_hb_) drain<::terraloc::ServerHeartbeat, HeartbeatMsg>(r_hb_, on_heartbeats_, true);
    }
  }

  TransportOptions o_;
  WakeListener listener_;
  fdds::DomainParticipant* pp_ = nullptr;
  fdds::Topic *t_att_ = nullptr, *t_est_ = nullptr, *t_ses_ = nullptr;
  fdds::Topic *t_stat_ = nullptr, *t_cmd_ = nullptr, *t_ack_ = nullptr;
  fdds::DataWriter *w_stat_ = nullptr, *w_cmd_ = nullptr, *w_ack_ = nullptr;
  fdds::DataReader *r_stat_ = nullptr, *r_cmd_ = nullptr, *r_ack_ = nullptr;
  fdds::Topic* t_hb_ = nullptr;
  fdds::DataWriter* w_hb_ = nullptr;
  fdds::DataReader* r_hb_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
  fdds::Topic *t_ho_ = nullptr, *t_shb_ = nullptr;
  std::vector<fdds::DataWriter*> w_att_, w_ses_;  ///< one per region (unsharded: one)
  std::mutex readers_mu_;
  std::vector<fdds::DataReader*> r_att_, r_ses_;  ///< guarded by readers_mu_ (add_regions appends)
  fdds::DataWriter *w_est_ = nullptr, *w_ho_ = nullptr, *w_shb_ = nullptr;
  fdds::DataReader *r_est_ = nullptr, *r_ho_ = nullptr, *r_shb_ = nullptr;
  // Fleet batches (o_.batch): topics, server reader/writer, client writer/reader.
  fdds::Topic *t_attb_ = nullptr, *t_estb_ = nullptr;
  fdds::DataReader* r_estb_ = nullptr;
  fdds::DataWriter* w_estb_ = nullptr;
  std::vector<fdds::DataWriter*> w_attb_;  ///< client: one per region (unsharded: one)
  std::vector<fdds::DataReader*> r_attb_;  ///< server: guarded by readers_mu_ (sharded: one per add_regions)
  SourceTable sources_;                                 ///< server: AttitudeBatch sources
  std::unique_ptr<EstimateBatcher> estimate_batcher_;   ///< server
  std::unique_ptr<AttitudeBatcher> attitude_batcher_;   ///< client
  std::atomic<std::uint64_t> estimate_batch_seq_{0};
  std::atomic<std::uint64_t> attitude_batch_seq_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  bool pending_ = false;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace

std::unique_ptr<Transport> make_fastdds_transport(const TransportOptions& opts) {
  return std::make_unique<FastDdsTransport>(opts);
}

}  // namespace terraloc::service
