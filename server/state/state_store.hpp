// The server's state database: one SQLite file in WAL mode holding one row
// per active vehicle session (schema in docs/FORMATS.md, "State database"),
// written in batched transactions by the checkpointer and read at start-up.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "session/session_snapshot.hpp"

struct sqlite3;

namespace terraloc::service {

inline constexpr const char* kStateFormat = "terraloc-state";
inline constexpr int kStateSchemaVersion = 1;
/// Part of the open() error when another process holds the file: never move such a file aside.
inline constexpr const char* kStateInUse = "in use by another process";
/// The open() error when the path is a directory, a device, a FIFO: never moved aside.
inline constexpr const char* kStateNotAFile = "not a regular file (give the path of a state database file)";

/// The `state:` configuration section.
struct StateOptions {
  std::string path;                    ///< state database file; empty: no checkpoints
  double checkpoint_interval_s = 1.0;  ///< how often changed sessions are written
  /// PRAGMA synchronous: "normal" (a commit can be lost on power loss, never on
  /// a process crash; the default) or "full" (fsync on every commit).
  std::string synchronous = "normal";
  /// A corrupt or foreign state file is renamed to <path>.bad-<UTC time> and a
  /// fresh one started, instead of refusing to start.
  bool move_aside_bad_file = false;

  Status IsValid() const;
};

/// What load_sessions() found: the decodable rows and a message per bad row.
struct LoadedState {
  std::vector<SessionSnapshot> sessions;
  std::vector<std::string> bad_rows;
};

class StateStore {
 public:
  /// Opens (creating if missing) the state database at `path`. Refuses, naming
  /// the file and the problem: not SQLite, corrupt (quick_check), not a
  /// terraloc state file, another schema version.
  static Result<std::unique_ptr<StateStore>> open(const std::string& path, const std::string& synchronous);
  /// The same checks as open() on an existing file, read-only, nothing created
  /// or locked (for --check-config): "ok", "new ..." / "empty ..." (open()
  /// creates it), or the error open() would give.
  static Result<std::string> check(const std::string& path);
  ~StateStore();
  StateStore(const StateStore&) = delete;
  StateStore& operator=(const StateStore&) = delete;

  /// Every saved session, decoded.
  Result<LoadedState> load_sessions();
  /// One transaction: upserts `changed` (already encoded in `blobs`, same
  /// order) and deletes `ended`. `changed` is only read for the plain columns.
  Status write(const std::vector<SessionSnapshot>& changed,
               const std::vector<std::vector<std::uint8_t>>& blobs, const std::vector<std::string>& ended);
  std::size_t row_count();
  const std::string& path() const { return path_; }

 private:
  StateStore(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  sqlite3* db_;
  std::string path_;
};

/// Renames `path` (and its -wal/-shm files) to `path`.bad-<UTC time>; returns the new name.
Result<std::string> move_state_aside(const std::string& path);

/// The open message as JSON (the readable open_msg column).
std::string open_message_json(const ControlMsg& m);

}  // namespace terraloc::service
