// terraloc-server as an object: composes the map, the state database, the
// session manager, the wire's server endpoint and the operator endpoint; start() brings
// them up in order, run() serves until a stop signal or stop(), then drains.
#pragma once

#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "app/memory_trim_policy.hpp"
#include "app/ops_sources.hpp"
#include "map/attitude_map.hpp"
#include "map/map_regions.hpp"
#include "server_config.hpp"
#include "session/metrics.hpp"

namespace terraloc::wire {
class ServerEndpoint;
}  // namespace terraloc::wire

namespace terraloc::service {

class Checkpointer;
class EstimateGate;
class FailoverController;
class OpsHttpServer;
class PeerStatusCache;
class RegionCoordinator;
class RegionOwnership;
class SessionManager;
class SessionStatusPublisher;
class StateStore;
class VehicleSession;

/// Process exit codes of the server.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;      ///< unexpected exception
inline constexpr int kExitBadConfig = 2;  ///< configuration, map, state database, bad flag
inline constexpr int kExitNoService = 3;  ///< DDS or the HTTP endpoint did not start

class ServerApp {
 public:
  /// `cfg`: the effective configuration (effective_server_config()).
  explicit ServerApp(ServerConfig cfg);
  ~ServerApp();
  ServerApp(const ServerApp&) = delete;
  ServerApp& operator=(const ServerApp&) = delete;

  /// --check-config: loads the map (and regions), checks the state database,
  /// prints the one-line summary. kExitOk or kExitBadConfig.
  int check_config(const std::string& config_file);

  /// Loads the map, opens the state database, starts DDS, claims the shard's
  /// regions, restores sessions, starts hot standby and the operator
  /// endpoint, tells systemd it is ready. kExitOk when serving, else the exit code.
  int start();

  /// Serves until one of `stop_signals` arrives (taken synchronously: they
  /// must be blocked in every thread) or stop() is called; then drains the
  /// queues, says goodbye to the hot-standby group, flushes the checkpoints
  /// and stops DDS. Returns the exit code. Only after start() returned kExitOk.
  int run(const sigset_t& stop_signals);

  /// Asks run() to return (within one tick). Thread-safe.
  void stop() { stop_requested_ = true; }

  const ServerConfig& config() const { return cfg_; }

 private:
  int load_map();
  int open_state();
  void build_sessions();
  void connect_transport();
  int claim_regions();
  void start_hot_standby();
  int start_http();
  OpsInputs ops_inputs();
  void tick(double t);
  void publish_status(bool all);
  void shutdown();

  bool is_active() const;
  /// Sharded: true (counted) if `e` must not go out: its region is not held,
  /// or the lease may have expired (fencing).
  bool fenced(const EstimateMsg& e);
  bool write_estimate(const EstimateMsg& e);
  double uptime() const;
  /// Restores the saved sessions `keep` accepts; false (logged) if the file could not be read.
  bool restore_sessions(const std::function<bool(VehicleSession&)>& keep);

  ServerConfig cfg_;
  std::optional<AttitudeMap> map_;
  std::optional<MapRegions> regions_;
  std::unique_ptr<StateStore> store_;
  std::unique_ptr<Checkpointer> checkpointer_;
  // DDS: the one transport, created after the state database, stopped first.
  std::unique_ptr<ServerEndpoint> transport_;
  std::chrono::steady_clock::time_point started_;
  std::atomic<std::size_t> publish_failures_{0};
  std::atomic<bool> ready_{false}, accepting_{true}, ha_running_{true}, status_all_now_{false};
  std::atomic<bool> stop_requested_{false};
  ServerMetrics metrics_;
  std::unique_ptr<FailoverController> failover_;
  std::unique_ptr<EstimateGate> gate_;
  std::unique_ptr<RegionOwnership> ownership_;
  std::unique_ptr<RegionCoordinator> coordinator_;
  /// Sharded: when each peer's ShardHeartbeat was first and last heard (the
  /// coordinator asks a region back from its holder once it has been heard 1 s).
  struct PeerHeard {
    std::chrono::steady_clock::time_point first, last;
  };
  std::mutex heard_mu_;
  std::map<std::string, PeerHeard> heard_;  // protected by heard_mu_
  std::unique_ptr<PeerStatusCache> peers_;
  std::unique_ptr<SessionManager> manager_;
  std::unique_ptr<SessionStatusPublisher> status_;
  MemoryTrimPolicy trim_;
  std::thread ha_thread_;
  std::unique_ptr<OpsHttpServer> http_;

  // Main loop timing [s of uptime].
  bool watchdog_ = false;
  std::uint64_t watchdog_us_ = 0;
  double next_watchdog_ = 0.0, next_log_ = 0.0, next_full_ = 0.0, next_status_ = 1.0, full_period_ = 5.0;
  std::uint64_t beat_ = 0;
};

}  // namespace terraloc::service
