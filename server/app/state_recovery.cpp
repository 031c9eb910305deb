// State database recovery at start: check, open or move aside, restore.
#include "app/state_recovery.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>

#include "session/log_text.hpp"

namespace terraloc::service {
namespace {

bool says(const std::string& error, const char* what) { return error.find(what) != std::string::npos; }

}  // namespace

Result<std::string> check_state_store(const StateOptions& o) {
  if (o.path.empty()) return std::string("off");
  auto st = StateStore::check(o.path);
  if (!st && (!o.move_aside_bad_file || says(st.error(), kStateNotAFile) || says(st.error(), kStateInUse)))
    return Error{st.error()};
  return o.path + " " + (st ? *st : "bad: moved aside at start (" + st.error() + ")");
}

Result<std::unique_ptr<StateStore>> open_state_store(const StateOptions& o) {
  if (o.path.empty()) return std::unique_ptr<StateStore>();
  auto st = StateStore::open(o.path, o.synchronous);
  if (!st && o.move_aside_bad_file && std::filesystem::is_regular_file(o.path) &&
      !says(st.error(), kStateInUse)) {
    spdlog::error("{}", st.error());
    auto moved = move_state_aside(o.path);
    if (!moved) return Error{moved.error()};
    spdlog::warn("moved the bad state database aside to '{}'; starting with a fresh one", *moved);
    st = StateStore::open(o.path, o.synchronous);
  }
  if (!st) {
    if (says(st.error(), kStateInUse))
      return Error{st.error() + ": is another terraloc-server running on it?"};
    if (says(st.error(), kStateNotAFile)) return Error{st.error()};
    return Error{st.error() + " (start with --state-move-aside to move it aside and begin a fresh one)"};
  }
  return std::move(st).value();
}

Result<RestoredSessions> restore_saved_sessions(
    StateStore& store, const AttitudeMap& map, const InputPolicy& policy,
    const std::function<bool(VehicleSession&)>& keep,
    const std::function<bool(std::unique_ptr<VehicleSession>)>& adopt) {
  const auto t_restore = std::chrono::steady_clock::now();
  auto loaded = store.load_sessions();
  if (!loaded) return Error{loaded.error()};
  for (const std::string& bad : loaded->bad_rows)
    spdlog::error("state database '{}': {}", store.path(), printable(bad));
  RestoredSessions r;
  r.saved = loaded->sessions.size() + loaded->bad_rows.size();
  r.bad_rows = loaded->bad_rows.size();
  for (const SessionSnapshot& snap : loaded->sessions) {
    auto sess = VehicleSession::restore(map, snap, policy);
    if (!sess) {
      spdlog::error("vehicle {}: saved session not restored: {}", printable(snap.open.vehicle_id),
                    printable(sess.error()));
      continue;
    }
    if (!keep(**sess)) {
      r.elsewhere++;
      continue;
    }
    if (adopt(std::move(sess).value())) r.adopted++;
  }
  spdlog::info(
      "state database {}: restored {} of {} saved sessions in {:.3f} s ({} unreadable rows{})", store.path(),
      r.adopted, r.saved, std::chrono::duration<double>(std::chrono::steady_clock::now() - t_restore).count(),
      r.bad_rows,
      r.elsewhere ? fmt::format(", {} in regions another server serves", r.elsewhere) : std::string());
  return r;
}

}  // namespace terraloc::service
