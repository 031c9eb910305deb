// SQLite implementation of the state database (C API): WAL journal, an
// exclusive lock held while the server runs, one upsert transaction per batch.
#include "state/state_store.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>

namespace terraloc::service {
namespace {

constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE sessions(
  vehicle_id TEXT PRIMARY KEY,
  open_msg TEXT NOT NULL,
  snapshot BLOB NOT NULL,
  samples INTEGER NOT NULL, accepted INTEGER NOT NULL, gated INTEGER NOT NULL, rejected INTEGER NOT NULL,
  last_seq INTEGER,
  last_sample_t_s REAL,
  updated_at REAL NOT NULL);
)sql";

struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

std::string describe(sqlite3* db, int rc) {
  switch (rc & 0xFF) {
    case SQLITE_NOTADB:
      return "not an SQLite database (file is not a database)";
    case SQLITE_CORRUPT:
      return fmt::format("corrupt file ({})", sqlite3_errmsg(db));
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return std::string(kStateInUse) + " (locked)";
    default:
      return db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  }
}

Result<Stmt> prepare(sqlite3* db, const char* sql) {
  sqlite3_stmt* s = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql, -1, &s, nullptr);
  if (rc != SQLITE_OK) return Error{describe(db, rc)};
  return Stmt(s);
}

std::string exec(sqlite3* db, const char* sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &err);
  if (rc == SQLITE_OK) return "";
  std::string m = (rc & 0xFF) == SQLITE_BUSY ? describe(db, rc) : err ? err : describe(db, rc);
  sqlite3_free(err);
  return m;
}

/// First column of the first row of `sql` as text ("" if none).
Result<std::string> scalar(sqlite3* db, const char* sql) {
  auto st = prepare(db, sql);
  if (!st) return Error{st.error()};
  const int rc = sqlite3_step(st->get());
  if (rc == SQLITE_DONE) return std::string();
  if (rc != SQLITE_ROW) return Error{describe(db, rc)};
  const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(st->get(), 0));
  return std::string(t ? t : "");
}

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

Status StateOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(checkpoint_interval_s >= 0.05 && checkpoint_interval_s <= 3600))
    return fail("checkpoint_interval_s must be in [0.05, 3600]");
  if (synchronous != "normal" && synchronous != "full") return fail("synchronous must be 'normal' or 'full'");
  return Status::Ok();
}

std::string open_message_json(const ControlMsg& m) {
  nlohmann::json j = {{"vehicle_id", m.vehicle_id},
                      {"sensor_profile", m.sensor_profile},
                      {"gyro_n", m.gyro_n},
                      {"gyro_b", m.gyro_b},
                      {"gyro_tc", m.gyro_tc},
                      {"attitude_mode", m.attitude_mode},
                      {"rate_hz", m.rate_hz},
                      {"t0_s", m.t0_s},
                      {"seed", m.seed},
                      {"route", m.route}};
  if (m.hint)
    j["hint"] = {{"segment", m.hint->segment},
                 {"s_m", m.hint->s_m},
                 {"sigma_s_m", m.hint->sigma_s_m},
                 {"v_mps", m.hint->v_mps},
                 {"sigma_v_mps", m.hint->sigma_v_mps}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

namespace {

/// What is wrong with an existing state file open on `db` ("" if nothing).
std::string check_existing(sqlite3* db) {
  auto qc = scalar(db, "PRAGMA quick_check");
  if (!qc) return qc.error();
  if (*qc != "ok") return "corrupt file (quick_check: " + *qc + ")";
  auto has_meta = scalar(db, "SELECT name FROM sqlite_master WHERE type='table' AND name='meta'");
  if (!has_meta) return has_meta.error();
  if (has_meta->empty()) return "not a terraloc state database (SQLite file without a 'meta' table)";
  auto format = scalar(db, "SELECT value FROM meta WHERE key='format'");
  if (!format) return format.error();
  if (*format != kStateFormat) return fmt::format("not a terraloc state database (meta.format = '{}')", *format);
  auto version = scalar(db, "SELECT value FROM meta WHERE key='schema_version'");
  if (!version) return version.error();
  if (*version != std::to_string(kStateSchemaVersion))
    return fmt::format("unsupported schema_version '{}' (this build reads {})", *version, kStateSchemaVersion);
  return {};
}

}  // namespace

Result<std::string> StateStore::check(const std::string& path) {
  auto bad = [&](const std::string& m) { return Error{fmt::format("state database '{}': {}", path, m)}; };
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(st)) return std::string("new (created at start)");
  if (!std::filesystem::is_regular_file(st)) return bad(std::string(kStateNotAFile));
  if (std::filesystem::file_size(path, ec) == 0) return std::string("empty (initialised at start)");
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> db(raw, sqlite3_close);
  if (rc != SQLITE_OK) return bad(describe(raw, rc));
  sqlite3_busy_timeout(raw, 500);
  if (std::string e = check_existing(raw); !e.empty()) {
    if (e.find("locked") != std::string::npos || e.find("busy") != std::string::npos)
      return bad(std::string(kStateInUse) + " (" + e + ")");
    return bad(e);
  }
  return std::string("ok");
}

Result<std::unique_ptr<StateStore>> StateStore::open(const std::string& path,
                                                     const std::string& synchronous) {
  auto bad = [&](const std::string& m) { return Error{fmt::format("state database '{}': {}", path, m)}; };
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
    return bad(std::string(kStateNotAFile));
  const bool fresh = !std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0;
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  std::unique_ptr<StateStore> store(new StateStore(raw, path));
  if (rc != SQLITE_OK) return bad(describe(raw, rc));
  sqlite3* db = raw;
  sqlite3_busy_timeout(db, 500);
  // One server per state file: the exclusive lock is taken by the first
  // transaction below and held until the connection closes (or the process dies).
  if (auto e = exec(db, "PRAGMA locking_mode=EXCLUSIVE"); !e.empty()) return bad(e);
  if (!fresh)
    if (std::string e = check_existing(db); !e.empty()) return bad(e);
  // 8 KiB pages hold three ~2 kB session rows (4 KiB pages hold one).
  if (fresh)
    if (auto e = exec(db, "PRAGMA page_size=8192"); !e.empty()) return bad(e);
  auto mode = scalar(db, "PRAGMA journal_mode=WAL");
  if (!mode) return bad(mode.error());
  if (*mode != "wal") return bad("cannot switch to WAL mode (journal_mode is '" + *mode + "')");
  if (auto e = exec(db, synchronous == "full" ? "PRAGMA synchronous=FULL" : "PRAGMA synchronous=NORMAL");
      !e.empty())
    return bad(e);
  if (fresh) {
    if (auto e = exec(db, "BEGIN IMMEDIATE"); !e.empty()) return bad(e);
    if (auto e = exec(db, kSchema); !e.empty()) return bad(e);
    const std::string meta = fmt::format(
        "INSERT INTO meta(key, value) VALUES('format', '{}'), ('schema_version', '{}'), ('created_at', "
        "'{:.3f}')",
        kStateFormat, kStateSchemaVersion, unix_now());
    if (auto e = exec(db, meta.c_str()); !e.empty()) return bad(e);
    if (auto e = exec(db, "COMMIT"); !e.empty()) return bad(e);
  } else {
    if (auto e = exec(db, "BEGIN IMMEDIATE"); !e.empty()) return bad(e);
    if (auto e = exec(db, "COMMIT"); !e.empty()) return bad(e);
  }
  return store;
}

StateStore::~StateStore() {
  if (db_) sqlite3_close(db_);
}

Result<LoadedState> StateStore::load_sessions() {
  auto st = prepare(db_, "SELECT vehicle_id, snapshot FROM sessions ORDER BY vehicle_id");
  if (!st) return Error{fmt::format("state database '{}': {}", path_, st.error())};
  LoadedState out;
  int rc = 0;
  while ((rc = sqlite3_step(st->get())) == SQLITE_ROW) {
    const auto* id = reinterpret_cast<const char*>(sqlite3_column_text(st->get(), 0));
    const auto* blob = static_cast<const std::uint8_t*>(sqlite3_column_blob(st->get(), 1));
    const auto n = static_cast<std::size_t>(sqlite3_column_bytes(st->get(), 1));
    const std::string vid = id ? id : "";
    auto s = decode_session_snapshot(blob, blob ? n : 0);
    if (!s) {
      out.bad_rows.push_back("row '" + vid + "': " + s.error());
    } else if (s->open.vehicle_id != vid) {
      out.bad_rows.push_back("row '" + vid + "': snapshot is of vehicle '" + s->open.vehicle_id + "'");
    } else {
      out.sessions.push_back(std::move(s).value());
    }
  }
  if (rc != SQLITE_DONE) return Error{fmt::format("state database '{}': {}", path_, describe(db_, rc))};
  return out;
}

Status StateStore::write(const std::vector<SessionSnapshot>& changed,
                         const std::vector<std::vector<std::uint8_t>>& blobs,
                         const std::vector<std::string>& ended) {
  auto bad = [&](const std::string& m) {
    exec(db_, "ROLLBACK");
    return Error{fmt::format("state database '{}': {}", path_, m)};
  };
  if (auto e = exec(db_, "BEGIN IMMEDIATE"); !e.empty())
    return Error{fmt::format("state database '{}': {}", path_, e)};
  auto up =
      prepare(db_,
              "INSERT INTO sessions(vehicle_id, open_msg, snapshot, samples, accepted, gated, rejected, "
              "last_seq, last_sample_t_s, updated_at) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10) "
              "ON CONFLICT(vehicle_id) DO UPDATE SET open_msg=?2, snapshot=?3, samples=?4, accepted=?5, "
              "gated=?6, rejected=?7, last_seq=?8, last_sample_t_s=?9, updated_at=?10");
  if (!up) return bad(up.error());
  const double now = unix_now();
  for (std::size_t i = 0; i < changed.size() && i < blobs.size(); ++i) {
    const SessionSnapshot& s = changed[i];
    sqlite3_stmt* q = up->get();
    sqlite3_bind_text(q, 1, s.open.vehicle_id.c_str(), -1, SQLITE_TRANSIENT);
    const std::string open = open_message_json(s.open);
    sqlite3_bind_text(q, 2, open.c_str(), -1, SQLITE_TRANSIENT);
    sqlite3_bind_blob(q, 3, blobs[i].data(), static_cast<int>(blobs[i].size()), SQLITE_STATIC);
    sqlite3_bind_int64(q, 4, static_cast<sqlite3_int64>(s.counters.samples));
    sqlite3_bind_int64(q, 5, static_cast<sqlite3_int64>(s.counters.accepted));
    sqlite3_bind_int64(q, 6, static_cast<sqlite3_int64>(s.counters.gated));
    sqlite3_bind_int64(q, 7, static_cast<sqlite3_int64>(s.counters.rejected_total()));
    if (s.has_seq)
      sqlite3_bind_int64(q, 8, static_cast<sqlite3_int64>(s.last_seq));
    else
      sqlite3_bind_null(q, 8);
    if (std::isfinite(s.last_sample_t_s))
      sqlite3_bind_double(q, 9, s.last_sample_t_s);
    else
      sqlite3_bind_null(q, 9);
    sqlite3_bind_double(q, 10, now);
    if (const int rc = sqlite3_step(q); rc != SQLITE_DONE) return bad(describe(db_, rc));
    sqlite3_reset(q);
  }
  if (!ended.empty()) {
    auto del = prepare(db_, "DELETE FROM sessions WHERE vehicle_id = ?1");
    if (!del) return bad(del.error());
    for (const std::string& id : ended) {
      sqlite3_bind_text(del->get(), 1, id.c_str(), -1, SQLITE_TRANSIENT);
      if (const int rc = sqlite3_step(del->get()); rc != SQLITE_DONE) return bad(describe(db_, rc));
      sqlite3_reset(del->get());
    }
  }
  if (auto e = exec(db_, "COMMIT"); !e.empty()) return bad(e);
  return Status::Ok();
}

std::size_t StateStore::row_count() {
  auto n = scalar(db_, "SELECT count(*) FROM sessions");
  return n ? static_cast<std::size_t>(std::stoull(n->empty() ? "0" : *n)) : 0;
}

Result<std::string> move_state_aside(const std::string& path) {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &tm);
  const std::string to = path + ".bad-" + stamp;
  std::error_code ec;
  std::filesystem::rename(path, to, ec);
  if (ec) return Error{fmt::format("cannot move '{}' to '{}': {}", path, to, ec.message())};
  for (const char* suffix : {"-wal", "-shm"}) {
    const std::string from = path + suffix;
    if (std::filesystem::exists(from, ec)) std::filesystem::rename(from, to + suffix, ec);
  }
  return to;
}

}  // namespace terraloc::service
