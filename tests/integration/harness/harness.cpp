// The integration checks' shared harness (harness.hpp).
#include "harness/harness.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <thread>

#include <httplib.h>

#include "sensor/attitude_sensor.hpp"
#include "track/sensor_model.hpp"

namespace terraloc::harness {

bool close_enough(double a, double b) { return a == b || std::abs(a - b) <= 1e-9 * (1.0 + std::abs(b)); }

pid_t spawn(const std::vector<std::string>& args_in, const std::string& log, int death_signal) {
  std::vector<std::string> args = args_in;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, death_signal);
    if (getppid() != parent) _exit(127);  // the check died before the prctl
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int reap(pid_t pid, double timeout_s) {
  const auto t0 = Clock::now();
  while (secs(t0) < timeout_s) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

bool wait_until(double timeout_s, const std::function<bool()>& done, int poll_ms) {
  const auto t0 = Clock::now();
  for (;;) {
    if (done()) return true;
    if (secs(t0) >= timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

std::vector<OfflineAnswer> offline_answers(const AttitudeMap& map, const SensorProfile& sensor, double rate_hz,
                                           const client::SessionSpec& spec,
                                           const std::vector<client::AttitudeReading>& readings) {
  AttitudeSensorOptions so;
  so.gyro = sensor.gyro;
  TerrainTracker offline(map, tracker_options_for(so, rate_hz, TrackerOptions{}));
  const auto& h = *spec.start;
  offline.start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, spec.t0_s);
  std::vector<OfflineAnswer> out;
  out.reserve(readings.size());
  for (const auto& r : readings) {
    AttitudeSample z;
    z.t_s = r.t_s;
    z.pitch_deg = r.pitch_deg;
    z.roll_deg = r.roll_deg;
    z.speed_mps = r.speed_mps;  // the odometer, as the client sends it
    OfflineAnswer a;
    a.verdict = offline.step(z);
    a.estimate = offline.estimate();
    out.push_back(a);
  }
  return out;
}

std::optional<std::string> get_text(int port, const char* path) {
  httplib::Client c("127.0.0.1", port);
  c.set_connection_timeout(1, 0);
  c.set_read_timeout(2, 0);
  auto r = c.Get(path);
  if (!r || r->status != 200) return std::nullopt;
  return r->body;
}

std::optional<nlohmann::json> get_json(int port, const char* path) {
  auto body = get_text(port, path);
  if (!body) return std::nullopt;
  nlohmann::json j = nlohmann::json::parse(*body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

bool wait_ready(int port, double timeout_s) {
  return wait_until(timeout_s, [port] {
    httplib::Client c("127.0.0.1", port);
    c.set_connection_timeout(0, 200000);
    auto r = c.Get("/readyz");
    return r && r->status == 200;
  });
}

}  // namespace terraloc::harness
