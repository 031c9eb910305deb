// Fast DDS transport: participant, three topics, the role's readers and
// writers with explicit QoS; reader listeners only wake the receive thread,
// which takes loanable-sequence batches.
#include "dds/fastdds_transport.hpp"

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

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
    pp_ = f->create_participant(o_.domain, fdds::PARTICIPANT_QOS_DEFAULT);
    if (pp_ == nullptr) return fail(why, "create_participant");
    fdds::TypeSupport ta(new service::fastdds::SafeTypeSupport<::terraloc::AttitudeSamplePubSubType>());
    fdds::TypeSupport te(new service::fastdds::SafeTypeSupport<::terraloc::PositionEstimatePubSubType>());
    fdds::TypeSupport tc(new service::fastdds::SafeTypeSupport<::terraloc::SessionControlPubSubType>());
    fdds::TypeSupport tst(new service::fastdds::SafeTypeSupport<::terraloc::SessionStatusPubSubType>());
    fdds::TypeSupport tcm(new service::fastdds::SafeTypeSupport<::terraloc::SessionCommandPubSubType>());
    fdds::TypeSupport tak(new service::fastdds::SafeTypeSupport<::terraloc::CommandAckPubSubType>());
    if (ta.register_type(pp_) != ReturnOk() || te.register_type(pp_) != ReturnOk() ||
        tc.register_type(pp_) != ReturnOk() || tst.register_type(pp_) != ReturnOk() ||
        tcm.register_type(pp_) != ReturnOk() || tak.register_type(pp_) != ReturnOk())
      return fail(why, "register_type");
    t_stat_ = pp_->create_topic(kStatusTopic, tst.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    t_cmd_ = pp_->create_topic(kCommandTopic, tcm.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    t_ack_ = pp_->create_topic(kAckTopic, tak.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!t_stat_ || !t_cmd_ || !t_ack_) return fail(why, "create_topic");
    t_att_ = pp_->create_topic(kAttitudeTopic, ta.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    t_est_ = pp_->create_topic(kEstimateTopic, te.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    t_ses_ = pp_->create_topic(kSessionTopic, tc.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (!t_att_ || !t_est_ || !t_ses_) return fail(why, "create_topic");
    pub_ = pp_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    sub_ = pp_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (!pub_ || !sub_) return fail(why, "create_publisher/subscriber");
    if (o_.role == TransportRole::kServer) {
      r_att_ = make_reader(t_att_, o_.history_depth);
      r_ses_ = make_reader(t_ses_, o_.control_depth);
      w_est_ = make_writer(t_est_, o_.history_depth);
      // Operator topics transient-local: see cyclone_transport.cpp.
      r_cmd_ = make_reader(t_cmd_, o_.control_depth, true);
      w_ack_ = make_writer(t_ack_, o_.control_depth, true);
      w_stat_ = make_writer(t_stat_, 1, true);
      if (!r_att_ || !r_ses_ || !w_est_ || !r_cmd_ || !w_ack_ || !w_stat_)
        return fail(why, "create reader/writer");
    } else if (o_.role == TransportRole::kOperator) {
      w_cmd_ = make_writer(t_cmd_, o_.control_depth, true);
      r_ack_ = make_reader(t_ack_, o_.control_depth, true);
      r_stat_ = make_reader(t_stat_, 1, true);
      if (!w_cmd_ || !r_ack_ || !r_stat_) return fail(why, "create reader/writer");
    } else {
      w_att_ = make_writer(t_att_, o_.history_depth);
      w_ses_ = make_writer(t_ses_, o_.control_depth);
      r_est_ = make_reader(t_est_, o_.history_depth);
      if (!w_att_ || !w_ses_ || !r_est_) return fail(why, "create reader/writer");
    }
    running_ = true;
    thread_ = std::thread([this] { receive_loop(); });
    return true;
  }

  bool publish(const EstimateMsg& m) override {
    if (!w_est_ || !fits_bounds(m)) return false;
    ::terraloc::PositionEstimate s;
    fastdds::to_idl(m, s);
    return w_est_->write(&s);
  }
  bool publish(const SampleMsg& m) override {
    if (!w_att_ || !fits_bounds(m)) return false;
    ::terraloc::AttitudeSample s;
    fastdds::to_idl(m, s);
    return w_att_->write(&s);
  }
  bool publish(const ControlMsg& m) override {
    if (!w_ses_ || !fits_bounds(m)) return false;
    ::terraloc::SessionControl s;
    fastdds::to_idl(m, s);
    return w_ses_->write(&s);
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

  /// Operator entities count only for the operator role.
  bool all_matched() const override {
    for (fdds::DataWriter* w : {w_att_, w_ses_, w_est_, w_cmd_}) {
      if (!w) continue;
      fdds::PublicationMatchedStatus st;
      if (w->get_publication_matched_status(st) != ReturnOk() || st.current_count == 0) return false;
    }
    for (fdds::DataReader* r : {r_att_, r_ses_, r_est_, r_ack_}) {
      if (!r) continue;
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
      pp_->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(pp_);
      pp_ = nullptr;
    }
    w_att_ = w_ses_ = w_est_ = nullptr;
    r_att_ = r_ses_ = r_est_ = nullptr;
    w_stat_ = w_cmd_ = w_ack_ = nullptr;
    r_stat_ = r_cmd_ = r_ack_ = nullptr;
  }

 private:
  static eprosima::fastrtps::types::ReturnCode_t ReturnOk() {
    return eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  static bool fail(std::string* why, const char* what) {
    if (why) *why = std::string("Fast DDS: ") + what + " failed";
    return false;
  }

  fdds::DataReader* make_reader(fdds::Topic* topic, int32_t depth, bool transient_local = false) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    common_qos(q, o_, depth);
    if (transient_local) q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    // Unlimited on readers: the default max_instances = 10 starves a fleet.
    q.resource_limits().max_samples = -1;
    q.resource_limits().max_instances = -1;
    q.resource_limits().max_samples_per_instance = -1;
    return sub_->create_datareader(topic, q, &listener_, fdds::StatusMask::data_available());
  }

  fdds::DataWriter* make_writer(fdds::Topic* topic, int32_t depth, bool transient_local = false) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    common_qos(q, o_, depth);
    if (transient_local) q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    // Finite and consistent on writers (-1 made every write fail).
    q.resource_limits().max_samples = o_.writer_max_instances * depth;
    q.resource_limits().max_instances = o_.writer_max_instances;
    q.resource_limits().max_samples_per_instance = depth;
    q.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
    // Fast's default heartbeat period is 3 s: at 100 Hz a keep-last writer
    // would hold 300 unacknowledged samples per vehicle. 100 ms as Cyclone.
    q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000u);
    return pub_->create_datawriter(topic, q, nullptr);
  }

  void wake() {
    {
      std::lock_guard l(mu_);
      pending_ = true;
    }
    cv_.notify_one();
  }

  template <typename Idl, typename Msg, typename Handler>
  void drain(fdds::DataReader* reader, Handler& handler) {
    std::vector<Msg> batch;
    for (;;) {
      fdds::LoanableSequence<Idl> data;
      fdds::SampleInfoSeq infos;
      if (reader->take(data, infos, static_cast<int32_t>(o_.take_batch)) != ReturnOk()) break;
      batch.clear();
      const auto n = data.length();
      for (decltype(data.length()) i = 0; i < n; ++i)
        if (infos[i].valid_data) batch.push_back(fastdds::from_idl(data[i]));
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
      if (r_ses_) drain<::terraloc::SessionControl, ControlMsg>(r_ses_, on_controls_);
      if (r_att_) drain<::terraloc::AttitudeSample, SampleMsg>(r_att_, on_samples_);
      if (r_est_) drain<::terraloc::PositionEstimate, EstimateMsg>(r_est_, on_estimates_);
      if (r_cmd_) drain<::terraloc::SessionCommand, CommandMsg>(r_cmd_, on_commands_);
      if (r_stat_) drain<::terraloc::SessionStatus, SessionStatusMsg>(r_stat_, on_statuses_);
      if (r_ack_) drain<::terraloc::CommandAck, CommandAck>(r_ack_, on_acks_);
    }
  }

  TransportOptions o_;
  WakeListener listener_;
  fdds::DomainParticipant* pp_ = nullptr;
  fdds::Topic *t_att_ = nullptr, *t_est_ = nullptr, *t_ses_ = nullptr;
  fdds::Topic *t_stat_ = nullptr, *t_cmd_ = nullptr, *t_ack_ = nullptr;
  fdds::DataWriter *w_stat_ = nullptr, *w_cmd_ = nullptr, *w_ack_ = nullptr;
  fdds::DataReader *r_stat_ = nullptr, *r_cmd_ = nullptr, *r_ack_ = nullptr;
  fdds::Publisher* pub_ = nullptr;
  fdds::Subscriber* sub_ = nullptr;
  fdds::DataWriter *w_att_ = nullptr, *w_ses_ = nullptr, *w_est_ = nullptr;
  fdds::DataReader *r_att_ = nullptr, *r_ses_ = nullptr, *r_est_ = nullptr;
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
