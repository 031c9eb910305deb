// The state database at start: checked (--check-config), opened (moving a
// bad file aside when allowed), and the saved sessions restored from it.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <string>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "session/vehicle_session.hpp"
#include "state/state_store.hpp"

namespace terraloc::service {

/// --check-config: what the start would find at `o.path`, as the summary's
/// "state" text ("off", "<path> <what check() found>", or "<path> bad: moved
/// aside at start (...)"). An error the start would stop on is the line to log.
Result<std::string> check_state_store(const StateOptions& o);

/// Opens the state database (nullptr when `o.path` is empty). A file that is
/// unreadable but ours to replace is, with o.move_aside_bad_file, renamed
/// aside (logged) and a fresh one opened. The error is the line to log
/// (the start exits with 2); it says what to do about it.
Result<std::unique_ptr<StateStore>> open_state_store(const StateOptions& o);

/// What restore_saved_sessions() did.
struct RestoredSessions {
  std::size_t adopted = 0;    ///< handed to the manager and taken
  std::size_t elsewhere = 0;  ///< restorable, but in regions another server serves
  std::size_t saved = 0;      ///< rows in the file, readable or not
  std::size_t bad_rows = 0;   ///< unreadable rows (left in the file)
};

/// Restores every saved session of `store` on `map`: each readable one that
/// `keep` accepts (it may also set the session's region) goes to `adopt`
/// (false: not taken). Logs bad rows, sessions not restored, and one summary
/// line. Rows that could not be restored are left in the file for
/// inspection; a session of that vehicle opened later overwrites its row.
Result<RestoredSessions> restore_saved_sessions(
    StateStore& store, const AttitudeMap& map, const InputPolicy& policy,
    const std::function<bool(VehicleSession&)>& keep,
    const std::function<bool(std::unique_ptr<VehicleSession>)>& adopt);

}  // namespace terraloc::service
