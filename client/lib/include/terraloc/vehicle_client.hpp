// The terraloc client library: a vehicle opens a tracking session on the
// server, publishes its attitude samples and receives its own position
// estimates (callback or polling). The DDS vendor is chosen at run time;
// no DDS type appears in this header.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

// Result<T> and Status, the project's error convention (installed beside this
// header as terraloc/core/status.hpp; in the source tree common/core/status.hpp).
#include "core/status.hpp"

namespace terraloc::client {

/// DDS Security documents of the connection's participant (PKI-DH
/// authentication, signed governance and permissions, AES-GCM). All empty:
/// unsecured. `scripts/security-init` writes them; deploy/security/README.md.
struct SecurityOptions {
  std::string identity_ca, identity_certificate, private_key;
  std::string permissions_ca, governance, permissions;
  /// DIR/{identity_ca.pem, permissions_ca.pem, governance.p7s} and
  /// DIR/IDENTITY/{identity.pem, identity_key.pem, permissions.p7s}.
  static SecurityOptions from_directory(const std::string& dir, const std::string& identity);
};

/// One DDS participant in this process, shared by any number of vehicles.
struct ConnectionOptions {
  std::string dds = "cyclone";  ///< "cyclone" | "fastdds"
  std::uint32_t domain = 0;
  /// create() waits this long for the server's endpoints to match.
  std::chrono::milliseconds match_timeout{10000};
  /// Vehicles (DDS instances) this connection's writers hold; a write for one
  /// more vehicle fails. Raise it for large simulated fleets (`terraloc load`).
  std::int32_t writer_max_instances = 500;
  SecurityOptions security{};
  /// Sharded deployment (docs/OPERATIONS.md): the servers' region count. Each
  /// vehicle's samples go to the partition of the region its server names;
  /// opens and closes go to every region. 0: unsharded servers.
  std::uint32_t regions = 0;
  /// Participant lease announced to the servers [s]; 0: the vendor default
  /// (10 s Cyclone, 20 s Fast DDS). A killed client's estimate reader stays
  /// matched at the server until its lease expires, and the server's writer
  /// then releases everything it kept for it at once (a Fast DDS server
  /// stalled every vehicle's answers for ~1 s with the 20 s default).
  /// In one process the first Cyclone connection's lease applies to all.
  double lease_duration_s = 2.0;
  /// Fleet batches (docs/SERVICE.md, "Fleet batches"): publish() only queues
  /// the sample; Connection::flush() (or 256 queued samples) sends every
  /// vehicle's queued samples as one AttitudeBatch, and the answers come back
  /// as EstimateBatch samples for this connection. Needs a server with
  /// `dds.batch: true`; not with security or regions. Off: one DDS sample per
  /// vehicle-sample each way.
  bool batch = false;
  /// With batch: this connection's source id (1..64 characters, unique in the
  /// domain); empty: "<hostname>-<pid>-<n>".
  std::string batch_source{};
  /// Read the answers in this participant's own answer partition too, where
  /// a routing server writes them (docs/SERVICE.md, "Answer routing"); off:
  /// the default partition only (every vehicle's answers, filtered by id).
  bool route_answers = true;
  /// Deliver every answer received, also one the same as an answer already
  /// delivered (diagnostics and tests that inspect the raw stream: a
  /// restarted server answers again, identically, what it had answered
  /// after its last checkpoint). Default: each such repeat is dropped and
  /// counted (VehicleClient::duplicates_dropped).
  bool deliver_repeats = false;

  /// The first problem found, if any; also checks that the security files
  /// (if any) are all set and readable.
  Status IsValid() const;
};

/// One IMU sample; NaN marks an absent optional field.
struct AttitudeReading {
  double t_s = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = NAN;
  double yaw_deg = NAN;
  double speed_mps = NAN;  ///< odometer
  double roll_rate_dps = NAN, pitch_rate_dps = NAN, yaw_rate_dps = NAN;
};

/// Known start position: segment, distance from its start intersection, speed.
struct StartHint {
  std::uint32_t segment = 0;
  double s_m = 0.0, sigma_s_m = 5.0;
  double v_mps = 0.0, sigma_v_mps = 2.0;
};

/// What the server needs to track this vehicle.
struct SessionSpec {
  std::string sensor_profile = "HG1700";  ///< catalog name; empty: gyro_* below
  double gyro_n = 0.0, gyro_b = 0.0, gyro_tc = 100.0;
  bool strapdown = false;  ///< attitude mode (false: direct)
  double rate_hz = 100.0;
  double t0_s = 0.0;                 ///< time of the start state (before the first sample)
  std::uint64_t seed = 1;            ///< unknown-start particle seed
  std::optional<StartHint> start;    ///< absent: the server searches the whole map
  std::vector<std::uint32_t> route;  ///< optional route hint (≤ 64 segments)
};

/// The server's estimate answering one sample.
struct PositionFix {
  double t_s = 0.0;
  std::uint64_t seq = 0;
  std::uint8_t verdict = 0;  ///< 0 accepted, 1 gated, 2 rejected input, 3 rejected time
  std::uint32_t segment = 0xFFFFFFFFu;
  double s_m = 0, sigma_s_m = 0, v_mps = 0, sigma_v_mps = 0;
  double x_m = 0, y_m = 0, lat_deg = 0, lon_deg = 0;
  std::uint8_t status = 0;  ///< 0 initializing, 1 tracking, 2 uncertain, 3 lost
  double nis = 0;
  std::uint8_t reason = 0;  ///< why the sample was rejected (0: not rejected; see reject_reason_name)
};

/// Name of a rejection code, e.g. "pitch_out_of_range" ("" for 0; docs/FORMATS.md lists them).
std::string reject_reason_name(std::uint8_t code);
/// Name of an open-refusal code, e.g. "unknown_sensor_profile" ("" for 0).
std::string open_refusal_name(std::uint8_t code);
/// A sharded server passed this vehicle on to the server of another region.
struct HandOverEvent {
  std::uint64_t seq = 0;  ///< the last sample the old server answered
  std::uint32_t to_region = 0;
  std::uint32_t segment = 0xFFFFFFFFu;  ///< where the old server had it then
  double s_m = 0;
  std::chrono::steady_clock::time_point received;  ///< when the client learned of it
};

class VehicleClient;

class Connection {
 public:
  /// Starts the participant and waits for the server; the reason if the
  /// options are invalid, DDS cannot start or no server matched in time.
  static Result<std::unique_ptr<Connection>> create(const ConnectionOptions& opts);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  /// Sends samples held back by the DDS vendor's write batching (Cyclone
  /// `Internal/WriteBatch` in CYCLONEDDS_URI) and, with
  /// ConnectionOptions::batch, the queued AttitudeBatch; call after
  /// publishing a burst of vehicles' samples. Cheap when nothing is pending.
  void flush();
  /// This connection's fleet-batch source id ("" without batch).
  const std::string& batch_source() const;
  /// Estimate-topic samples this participant's readers delivered (answers and
  /// session events, each vehicle's of a fleet batch counted), and how many of
  /// them were for vehicles this connection does not hold (another
  /// participant's: the cost of answers not routed to their vehicle).
  std::uint64_t estimates_received() const;
  std::uint64_t estimates_for_others() const;

  struct Impl;

 private:
  explicit Connection(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
  friend class VehicleClient;
};

class VehicleClient {
 public:
  /// `id`: 1..32 bytes, no control character (longer ids would be dropped unseen by the DDS
  /// reader, so open() and publish() refuse them). The connection must outlive the client.
  VehicleClient(Connection& conn, std::string id);
  /// Ok if `id` can be used as a vehicle id; otherwise the error says what is wrong.
  static Status valid_id(const std::string& id);
  ~VehicleClient();  ///< closes the session if open() succeeded
  VehicleClient(const VehicleClient&) = delete;
  VehicleClient& operator=(const VehicleClient&) = delete;

  /// Opens the session and waits for the server's acknowledgement, re-sending
  /// the request every 500 ms until `timeout`. If this client had opened
  /// before, the old session is closed first (restart). The server refuses an
  /// open with other parameters while another open session has this id
  /// ("already_open"): close() first. A refusal's error names the server's
  /// refusal code; last_error() keeps the same message.
  Status open(const SessionSpec& spec, std::chrono::milliseconds timeout);
  /// Publishes one sample (sequence numbers are assigned 0, 1, 2...). False if
  /// the id is invalid or the write failed (last_error() says which).
  bool publish(const AttitudeReading& r);
  /// Ends the session with an explicit close message (also after a refused open).
  void close();
  /// Why the last open() or publish() failed ("" if it did not).
  const std::string& last_error() const { return last_error_; }

  /// Callback mode: called on the library's receive thread (keep it short).
  void on_fix(std::function<void(const PositionFix&)> cb);
  /// Polling mode (when no callback is set): every fix received since the last poll.
  std::vector<PositionFix> poll();
  /// Waits until `n` fixes in total have arrived; false on timeout.
  bool wait_for_fixes(std::size_t n, std::chrono::milliseconds timeout);

  const std::string& id() const { return id_; }
  std::uint64_t published() const { return next_seq_; }
  std::size_t fixes_received() const;
  /// Answers received again, the same as one already delivered, and dropped:
  /// a hot-standby server taking over re-sends its last `ha.replay_window_s`
  /// of answers so none in flight is lost (docs/RELIABILITY.md, "Hot
  /// standby"). An answer for a delivered seq with other content (a server
  /// restarted from its checkpoint answers anew) is delivered.
  std::size_t duplicates_dropped() const;
  /// Sharded: the region whose partition takes this vehicle's samples now.
  std::uint32_t region() const;
  /// Sharded: every hand-over so far, oldest first.
  std::vector<HandOverEvent> handovers() const;

  struct State;

 private:
  Connection* conn_;
  std::string id_;
  std::shared_ptr<State> state_;
  std::uint64_t next_seq_ = 0;
  bool open_ = false;
  bool open_sent_ = false;  ///< an open was written since the last close
  std::string last_error_;
};

}  // namespace terraloc::client
