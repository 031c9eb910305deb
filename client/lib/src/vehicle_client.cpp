// Implementation of the client library over the wire layer's vehicle
// endpoint: one per Connection, estimates demultiplexed to vehicles by id.
#include "terraloc/vehicle_client.hpp"

#include <algorithm>
#include <condition_variable>
#include <unordered_map>
#include <mutex>
#include <atomic>
#include <unistd.h>

#include "core/seq_window.hpp"
#include "wire/endpoints.hpp"

namespace terraloc::client {

using wire::ControlKind;
using wire::ControlMsg;
using wire::EstimateKind;
using wire::EstimateMsg;
using wire::SampleMsg;

struct VehicleClient::State {
  std::mutex mu;
  std::condition_variable cv;
  std::function<void(const PositionFix&)> callback;
  std::vector<PositionFix> pending;
  std::size_t received = 0;
  int acks = 0, refusals = 0;
  std::uint8_t refusal_code = 0;  ///< of the last refusal
  std::uint32_t region = 0;  ///< sharded: partition of this vehicle's samples
  std::vector<HandOverEvent> handovers;
  SeqWindow seen;              ///< answer seqs of this session delivered so far
  std::size_t duplicates = 0;  ///< answers dropped: their seq was delivered already
};

namespace {
/// The public view of an answer: the wire's EstimateMsg (converted from
/// either vendor's IDL by the wire layer) without routing fields (kind,
/// region, source). Named fields, so a field added to either side is not
/// shifted into another's place.
PositionFix to_fix(const EstimateMsg& e) {
  return PositionFix{.t_s = e.t_s,
                     .seq = e.seq,
                     .verdict = e.verdict,
                     .segment = e.segment,
                     .s_m = e.s_m,
                     .sigma_s_m = e.sigma_s_m,
                     .v_mps = e.v_mps,
                     .sigma_v_mps = e.sigma_v_mps,
                     .x_m = e.x_m,
                     .y_m = e.y_m,
                     .lat_deg = e.lat_deg,
                     .lon_deg = e.lon_deg,
                     .status = e.status,
                     .nis = e.nis,
                     .reason = e.reason};
}
/// FNV-1a over an answer's fields: tells a re-sent answer (the same) from an
/// answer given anew for the same seq (a restarted server's).
std::uint32_t digest(const PositionFix& f) {
  std::uint32_t h = 2166136261u;
  auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 16777619u;
  };
  for (double d : {f.t_s, f.s_m, f.sigma_s_m, f.v_mps, f.sigma_v_mps, f.x_m, f.y_m, f.lat_deg, f.lon_deg, f.nis})
    mix(&d, sizeof d);
  mix(&f.segment, sizeof f.segment);
  for (std::uint8_t b : {f.verdict, f.status, f.reason}) mix(&b, 1);
  return h;
}
}  // namespace

struct Connection::Impl {
  std::unique_ptr<wire::VehicleEndpoint> transport;
  std::uint32_t regions = 0;
  std::string batch_source;
  bool deliver_repeats = false;
  std::mutex mu;
  std::unordered_map<std::string, std::shared_ptr<VehicleClient::State>> vehicles;  ///< looked up per estimate
  std::atomic<std::uint64_t> received{0}, for_others{0};

  void dispatch(std::vector<EstimateMsg>& batch) {
    std::lock_guard lock(mu);
    received.fetch_add(batch.size(), std::memory_order_relaxed);
    for (const EstimateMsg& e : batch) {
      auto it = vehicles.find(e.vehicle_id);
      if (it == vehicles.end()) {  // another participant's vehicle
        for_others.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      VehicleClient::State& s = *it->second;
      std::function<void(const PositionFix&)> cb;
      const PositionFix f = to_fix(e);
      {
        std::lock_guard l(s.mu);
        if (e.kind == EstimateKind::kOpened) s.acks++;
        if (e.kind == EstimateKind::kRefused) {
          s.refusals++;
          s.refusal_code = e.reason;
        }
        // A hand-over into the region it already publishes to is a region
        // handed back between servers, not a border crossing: not listed.
        const bool moves = e.region != s.region;
        if (e.region != wire::kNoRegionId && e.region < std::max<std::uint32_t>(regions, 1))
          s.region = e.region;
        if (e.kind == EstimateKind::kHandedOver && moves)
          s.handovers.push_back({e.seq, e.region, e.segment, e.s_m, std::chrono::steady_clock::now()});
        if (e.kind == EstimateKind::kAnswer && !s.seen.insert(e.seq, digest(f)) && !deliver_repeats) {
          s.duplicates++;  // re-sent by a server taking over: delivered once
          continue;
        }
        if (e.kind == EstimateKind::kAnswer) {
          if (s.callback)
            cb = s.callback;
          else
            s.pending.push_back(f);
        }
      }
      // Outside the vehicle's lock (the callback may poll); the registry lock
      // keeps the VehicleClient alive meanwhile.
      if (cb) cb(f);
      if (e.kind == EstimateKind::kAnswer) {
        std::lock_guard l(s.mu);
        s.received++;
      }
      s.cv.notify_all();
    }
  }
};

namespace {
wire::SecurityFiles to_files(const SecurityOptions& s) {
  return {s.identity_ca,    s.identity_certificate, s.private_key,
          s.permissions_ca, s.governance,           s.permissions};
}
}  // namespace

SecurityOptions SecurityOptions::from_directory(const std::string& dir, const std::string& identity) {
  const auto f = wire::SecurityFiles::from_directory(dir, identity);
  return {f.identity_ca,    f.identity_certificate, f.private_key,
          f.permissions_ca, f.governance,           f.permissions};
}

std::string reject_reason_name(std::uint8_t code) { return std::string(wire::reject_reason_name(code)); }
std::string open_refusal_name(std::uint8_t code) { return std::string(wire::open_refusal_name(code)); }

Status VehicleClient::valid_id(const std::string& id) {
  std::optional<std::string> problem = wire::vehicle_id_problem(id);
  if (!problem) return Status::Ok();
  return Error{std::move(*problem)};
}

Status ConnectionOptions::IsValid() const {
  if (!wire::parse_vendor(dds)) return Error{"dds must be cyclone or fastdds, not '" + dds + "'"};
  if (writer_max_instances < 1) return Error{"writer_max_instances must be >= 1"};
  if (domain > 232) return Error{"domain must be in [0, 232]"};
  if (regions > 64) return Error{"regions must be in [0, 64]"};
  if (!(lease_duration_s == 0.0 || (lease_duration_s >= 1.0 && lease_duration_s <= 3600.0)))
    return Error{"lease_duration_s must be 0 (vendor default) or in [1, 3600]"};
  if (Status st = to_files(security).IsValid(); !st) return st;
  if (batch) {
    if (to_files(security).enabled())
      return Error{"batch is not available with DDS Security (the permissions grant attitude per vehicle)"};
    if (batch_source.size() > wire::kMaxSourceIdLength)
      return Error{"batch_source has " + std::to_string(batch_source.size()) + " characters (1..64 allowed)"};
  } else if (!batch_source.empty()) {
    return Error{"batch_source is set but batch is off"};
  }
  return Status::Ok();
}

Connection::Connection(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
void Connection::flush() { impl_->transport->flush(); }
const std::string& Connection::batch_source() const { return impl_->batch_source; }
std::uint64_t Connection::estimates_received() const { return impl_->received.load(std::memory_order_relaxed); }
std::uint64_t Connection::estimates_for_others() const {
  return impl_->for_others.load(std::memory_order_relaxed);
}
Connection::~Connection() {
  if (impl_ && impl_->transport) {
    impl_->transport->flush();  // queued batch samples
    impl_->transport->stop();
  }
}

Result<std::unique_ptr<Connection>> Connection::create(const ConnectionOptions& o) {
  if (Status st = o.IsValid(); !st) return Error{st.error()};
  wire::TransportOptions t;
  t.vendor = *wire::parse_vendor(o.dds);
  t.domain = o.domain;
  t.writer_max_instances = o.writer_max_instances;
  t.security = to_files(o.security);
  t.regions = o.regions;
  t.lease_duration_s = o.lease_duration_s;
  t.batch = o.batch;
  t.route_answers = o.route_answers;
  if (o.batch) {
    t.batch_source = o.batch_source;
    if (t.batch_source.empty()) {
      static std::atomic<int> n{0};
      char host[64] = {};
      gethostname(host, sizeof host - 1);
      t.batch_source = std::string(host).substr(0, 40) + "-" + std::to_string(getpid()) + "-" + std::to_string(n++);
    }
  }
  auto impl = std::make_unique<Connection::Impl>();
  impl->batch_source = t.batch_source;
  impl->deliver_repeats = o.deliver_repeats;
  impl->regions = o.regions;
  impl->transport = wire::make_vehicle_endpoint(t);
  Impl* raw = impl.get();
  impl->transport->set_estimate_handler([raw](std::vector<EstimateMsg>& b) { raw->dispatch(b); });
  if (Status st = impl->transport->start(); !st) return Error{st.error()};
  if (!impl->transport->wait_matched(o.match_timeout)) {
    std::string why =
        std::string("no terraloc-server") + (o.batch ? " with fleet batches" : "") + " matched on " + o.dds +
        " domain " + std::to_string(o.domain) +
        (o.regions > 0 ? " in every one of the " + std::to_string(o.regions) +
                             " region partitions (are the servers sharded over as many regions?)"
                       : " (sharded servers need the client's region count)") +
        (o.batch ? "; batching clients need servers started with --batch (dds.batch: true)" : "");
    if (t.security.enabled())
      why +=
          " (secured: the server must trust the same CAs; between vendors the Cyclone side needs "
          "the lower GUID prefix, see deploy/security/README.md)";
    impl->transport->stop();
    return Error{std::move(why)};
  }
  return std::unique_ptr<Connection>(new Connection(std::move(impl)));
}

VehicleClient::VehicleClient(Connection& conn, std::string id)
    : conn_(&conn), id_(std::move(id)), state_(std::make_shared<State>()) {
  std::lock_guard lock(conn_->impl_->mu);
  conn_->impl_->vehicles[id_] = state_;
}

VehicleClient::~VehicleClient() {
  if (open_) close();  // never a refused session: it may be another process's
  std::lock_guard lock(conn_->impl_->mu);
  conn_->impl_->vehicles.erase(id_);
}

Status VehicleClient::open(const SessionSpec& spec, std::chrono::milliseconds timeout) {
  auto failed = [&](std::string w) {
    last_error_ = std::move(w);
    return Error{last_error_};
  };
  if (const Status id_ok = valid_id(id_); !id_ok) return failed(id_ok.error());
  if (open_) close();  // restart: the server refuses other parameters while a session is open
  last_error_.clear();
  ControlMsg m;
  m.vehicle_id = id_;
  m.kind = ControlKind::kOpen;
  m.sensor_profile = spec.sensor_profile;
  m.gyro_n = spec.gyro_n;
  m.gyro_b = spec.gyro_b;
  m.gyro_tc = spec.gyro_tc;
  m.attitude_mode = spec.strapdown ? 1 : 0;
  m.rate_hz = spec.rate_hz;
  m.t0_s = spec.t0_s;
  m.seed = spec.seed;
  if (spec.start)
    m.hint = wire::PositionHint{spec.start->segment, spec.start->s_m, spec.start->sigma_s_m,
                                   spec.start->v_mps, spec.start->sigma_v_mps};
  m.route = spec.route;
  if (!wire::fits_bounds(m))
    return failed("profile name (<= 32 characters) or route hint (<= 64) out of bounds");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  std::unique_lock lock(state_->mu);
  state_->seen.reset();  // the new session numbers its samples from 0 again
  const int acks0 = state_->acks, refusals0 = state_->refusals;
  while (std::chrono::steady_clock::now() < deadline) {
    lock.unlock();
    bool sent = true;  // sharded: every region's partition, the start region's server answers
    for (std::uint32_t r = 0; r < std::max<std::uint32_t>(conn_->impl_->regions, 1); ++r)
      sent = conn_->impl_->transport->publish_to(r, m) && sent;
    lock.lock();
    if (!sent) break;
    open_sent_ = true;
    const auto step = std::min(deadline, std::chrono::steady_clock::now() + std::chrono::milliseconds(500));
    state_->cv.wait_until(lock, step, [&] { return state_->acks > acks0 || state_->refusals > refusals0; });
    if (state_->refusals > refusals0)
      return failed("server refused the session: " + open_refusal_name(state_->refusal_code) +
                    (state_->refusal_code == wire::wire_code(wire::OpenRefusal::kAlreadyOpen)
                         ? " (another open session has this id; close() it first)"
                         : ""));
    if (state_->acks > acks0) {
      open_ = true;
      next_seq_ = 0;
      return Status::Ok();
    }
  }
  return failed("no acknowledgement from the server");
}

bool VehicleClient::publish(const AttitudeReading& r) {
  if (const Status id_ok = valid_id(id_); !id_ok) {
    last_error_ = id_ok.error();
    return false;
  }
  SampleMsg m;
  m.vehicle_id = id_;
  m.seq = next_seq_;
  m.t_s = r.t_s;
  m.pitch_deg = r.pitch_deg;
  m.has_roll = !std::isnan(r.roll_deg);
  m.roll_deg = m.has_roll ? r.roll_deg : 0.0;
  m.yaw_deg = std::isnan(r.yaw_deg) ? 0.0 : r.yaw_deg;
  m.has_speed = !std::isnan(r.speed_mps);
  m.speed_mps = m.has_speed ? r.speed_mps : 0.0;
  m.has_rates = !std::isnan(r.pitch_rate_dps);
  if (m.has_rates) {
    m.roll_rate_dps = std::isnan(r.roll_rate_dps) ? 0.0 : r.roll_rate_dps;
    m.pitch_rate_dps = r.pitch_rate_dps;
    m.yaw_rate_dps = std::isnan(r.yaw_rate_dps) ? 0.0 : r.yaw_rate_dps;
  }
  std::uint32_t region = 0;
  {
    std::lock_guard l(state_->mu);
    region = state_->region;
  }
  if (!conn_->impl_->transport->publish_to(region, m)) {
    last_error_ = "DDS write failed";
    return false;
  }
  next_seq_++;
  return true;
}

void VehicleClient::close() {
  if (!open_ && !open_sent_) return;
  ControlMsg m;
  m.vehicle_id = id_;
  m.kind = ControlKind::kClose;
  for (std::uint32_t r = 0; r < std::max<std::uint32_t>(conn_->impl_->regions, 1); ++r)
    conn_->impl_->transport->publish_to(r, m);
  open_ = false;
  open_sent_ = false;
}

void VehicleClient::on_fix(std::function<void(const PositionFix&)> cb) {
  std::lock_guard l(state_->mu);
  state_->callback = std::move(cb);
}

std::vector<PositionFix> VehicleClient::poll() {
  std::lock_guard l(state_->mu);
  std::vector<PositionFix> out;
  out.swap(state_->pending);
  return out;
}

bool VehicleClient::wait_for_fixes(std::size_t n, std::chrono::milliseconds timeout) {
  std::unique_lock l(state_->mu);
  return state_->cv.wait_for(l, timeout, [&] { return state_->received >= n; });
}

std::size_t VehicleClient::fixes_received() const {
  std::lock_guard l(state_->mu);
  return state_->received;
}

}  // namespace terraloc::client

namespace terraloc::client {

std::size_t VehicleClient::duplicates_dropped() const {
  std::lock_guard l(state_->mu);
  return state_->duplicates;
}

std::uint32_t VehicleClient::region() const {
  std::lock_guard l(state_->mu);
  return state_->region;
}

std::vector<HandOverEvent> VehicleClient::handovers() const {
  std::lock_guard l(state_->mu);
  return state_->handovers;
}

}  // namespace terraloc::client
