// SQLite storage of the terrain map (C API), with schema and checksum checks.
#include "map/map_store.hpp"

#include "map/synth_network.hpp"

#include <sqlite3.h>

#include <bit>
#include <cmath>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fmt/format.h>
#include <memory>
#include <vector>

#include "io/text_file.hpp"
#include "core/crc32.hpp"
#include "map/map_builder.hpp"

namespace terraloc {
namespace {

static_assert(std::endian::native == std::endian::little,
              "map blobs are little-endian; add byte swapping for big-endian hosts");

/// Bounds of the numbers a map file holds (docs/FORMATS.md): the origin's
/// ellipsoidal height from the Dead Sea (−430 m) to the highest roads
/// (5,800 m) with margin; sample spacing from 1 cm to 1 km; local east/north
/// coordinates within 20,000 km (half the Earth's circumference).
constexpr double kMinOriginHeightM = -1000.0, kMaxOriginHeightM = 10000.0;
constexpr double kMinSpacingM = 0.01, kMaxSpacingM = 1000.0;
constexpr double kMaxLocalCoordM = 2.0e7;

constexpr const char* kSchema = R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE nodes(id INTEGER PRIMARY KEY, east_m REAL NOT NULL, north_m REAL NOT NULL);
CREATE TABLE segments(id INTEGER PRIMARY KEY, start_node INTEGER NOT NULL, end_node INTEGER NOT NULL,
  length_m REAL NOT NULL, spacing_m REAL NOT NULL, reverse INTEGER, name TEXT NOT NULL,
  polyline BLOB NOT NULL, polyline_crc32 INTEGER NOT NULL);
CREATE TABLE profiles(segment_id INTEGER NOT NULL, kind TEXT NOT NULL CHECK(kind IN ('pitch','roll','pitch_var')),
  sample_count INTEGER NOT NULL, samples BLOB NOT NULL, crc32 INTEGER NOT NULL,
  PRIMARY KEY(segment_id, kind));
)sql";

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

std::string describe(sqlite3* db, int rc) {
  switch (rc & 0xFF) {
    case SQLITE_NOTADB: return "not an SQLite database (file is not a database)";
    case SQLITE_CORRUPT: return fmt::format("corrupt or truncated file ({})", sqlite3_errmsg(db));
    default: return sqlite3_errmsg(db);
  }
}

Result<Stmt> prepare(sqlite3* db, const char* sql) {
  sqlite3_stmt* s = nullptr;
  const int rc = sqlite3_prepare_v2(db, sql, -1, &s, nullptr);
  if (rc != SQLITE_OK) return Error{describe(db, rc)};
  return Stmt(s);
}

std::string exact(double v) { return fmt::format("{:.17g}", v); }

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Result<std::uintmax_t> write_db(const AttitudeMap& map, const std::string& path,
                                const std::string& description) {
  sqlite3* raw = nullptr;
  int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  Db db(raw);
  if (rc != SQLITE_OK) return Error{fmt::format("cannot create '{}': {}", path, describe(raw, rc))};
  auto exec = [&](const char* sql) -> std::string {
    char* err = nullptr;
    if (sqlite3_exec(db.get(), sql, nullptr, nullptr, &err) != SQLITE_OK) {
      std::string m = err ? err : "unknown error";
      sqlite3_free(err);
      return m;
    }
    return "";
  };
  for (const char* sql : {"PRAGMA journal_mode=OFF", "PRAGMA synchronous=OFF", "BEGIN", kSchema})
    if (auto e = exec(sql); !e.empty()) return Error{fmt::format("writing '{}': {}", path, e)};

  auto fail = [&](const char* what) {
    return Error{fmt::format("writing '{}' ({}): {}", path, what, sqlite3_errmsg(db.get()))};
  };
  {
    auto st = prepare(db.get(), "INSERT INTO meta(key, value) VALUES(?, ?)");
    if (!st) return Error{st.error()};
    const GeoOrigin& o = map.origin();
    const std::vector<std::pair<std::string, std::string>> meta = {
        {"format", kMapFormat},
        {"schema_version", std::to_string(kMapSchemaVersion)},
        {"origin_lat_deg", exact(o.lat_deg)},
        {"origin_lon_deg", exact(o.lon_deg)},
        {"origin_height_m", exact(o.height_m)},
        {"spacing_m", exact(map.nominal_spacing_m())},
        {"node_count", std::to_string(map.node_count())},
        {"segment_count", std::to_string(map.segment_count())},
        {"total_length_m", exact(map.total_length_m())},
        {"mismatch_known", map.mismatch().known ? "1" : "0"},
        {"mismatch_offset_std_deg", exact(map.mismatch().offset_std_deg)},
        {"mismatch_offset_length_m", exact(map.mismatch().offset_length_m)},
        {"mismatch_white_std_deg", exact(map.mismatch().white_std_deg)},
        {"mismatch_white_length_m", exact(map.mismatch().white_length_m)},
        {"survey_passes", std::to_string(map.mismatch().passes)},
        {"created_utc", utc_now()},
        {"created_by", "terraloc 0.1.0"},
        {"description", description}};
    for (const auto& [k, v] : meta) {
      sqlite3_bind_text(st->get(), 1, k.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(st->get(), 2, v.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(st->get()) != SQLITE_DONE) return fail("meta");
      sqlite3_reset(st->get());
    }
  }
  {
    auto st = prepare(db.get(), "INSERT INTO nodes(id, east_m, north_m) VALUES(?, ?, ?)");
    if (!st) return Error{st.error()};
    for (NodeId i = 0; i < map.node_count(); ++i) {
      const Eigen::Vector2d p = map.node_xy(i);
      sqlite3_bind_int64(st->get(), 1, i);
      sqlite3_bind_double(st->get(), 2, p.x());
      sqlite3_bind_double(st->get(), 3, p.y());
      if (sqlite3_step(st->get()) != SQLITE_DONE) return fail("nodes");
      sqlite3_reset(st->get());
    }
  }
  {
    auto seg = prepare(db.get(),
                       "INSERT INTO segments(id, start_node, end_node, length_m, spacing_m, reverse, name, "
                       "polyline, polyline_crc32) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?)");
    auto prof = prepare(db.get(),
                        "INSERT INTO profiles(segment_id, kind, sample_count, samples, crc32) VALUES(?, ?, ?, ?, ?)");
    if (!seg) return Error{seg.error()};
    if (!prof) return Error{prof.error()};
    for (SegmentId i = 0; i < map.segment_count(); ++i) {
      const Segment& s = map.segment(i);
      const auto poly = map.polyline(i);
      sqlite3_stmt* q = seg->get();
      sqlite3_bind_int64(q, 1, i);
      sqlite3_bind_int64(q, 2, s.start);
      sqlite3_bind_int64(q, 3, s.end);
      sqlite3_bind_double(q, 4, s.length_m);
      sqlite3_bind_double(q, 5, s.spacing_m);
      if (s.reverse == kNoSegment) sqlite3_bind_null(q, 6);
      else sqlite3_bind_int64(q, 6, s.reverse);
      sqlite3_bind_text(q, 7, s.name.c_str(), -1, SQLITE_TRANSIENT);
      const auto pbytes = static_cast<int>(poly.size_bytes());
      sqlite3_bind_blob(q, 8, poly.data(), pbytes, SQLITE_STATIC);
      sqlite3_bind_int64(q, 9, crc32(poly.data(), poly.size_bytes()));
      if (sqlite3_step(q) != SQLITE_DONE) return fail("segments");
      sqlite3_reset(q);
      for (const char* kind : {"pitch", "roll", "pitch_var"}) {
        const auto v = std::strcmp(kind, "pitch") == 0  ? map.pitch_samples(i)
                       : std::strcmp(kind, "roll") == 0 ? map.roll_samples(i)
                                                        : map.pitch_variance_samples(i);
        if (v.empty()) continue;
        sqlite3_stmt* p = prof->get();
        sqlite3_bind_int64(p, 1, i);
        sqlite3_bind_text(p, 2, kind, -1, SQLITE_STATIC);
        sqlite3_bind_int64(p, 3, static_cast<sqlite3_int64>(v.size()));
        sqlite3_bind_blob(p, 4, v.data(), static_cast<int>(v.size_bytes()), SQLITE_STATIC);
        sqlite3_bind_int64(p, 5, crc32(v.data(), v.size_bytes()));
        if (sqlite3_step(p) != SQLITE_DONE) return fail("profiles");
        sqlite3_reset(p);
      }
    }
  }
  if (auto e = exec("COMMIT"); !e.empty()) return Error{fmt::format("writing '{}': {}", path, e)};
  db.reset();
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) return Error{fmt::format("writing '{}': {}", path, ec.message())};
  return size;
}

}  // namespace

Result<std::uintmax_t> save_map(const AttitudeMap& map, const std::string& path,
                                const std::string& description) {
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  std::filesystem::remove(tmp, ec);
  auto r = write_db(map, tmp, description);
  if (!r) {
    std::filesystem::remove(tmp, ec);
    return r;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Error{fmt::format("cannot rename '{}' to '{}': {}", tmp, path, ec.message())};
  return r;
}

namespace {

/// Opens read-only and checks the file is a complete terraloc map of our schema.
Result<Db> open_checked(const std::string& path, std::vector<std::pair<std::string, std::string>>* meta) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return Error{fmt::format("map '{}': no such file", path)};
  // Not a directory, FIFO or device (sqlite would block on a FIFO).
  if (auto reg = io::check_regular_file(path, UINTMAX_MAX); !reg) return Error{fmt::format("map {}", reg.error())};
  const auto file_bytes = std::filesystem::file_size(path, ec);
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr);
  Db db(raw);
  if (rc != SQLITE_OK) return Error{fmt::format("map '{}': {}", path, describe(raw, rc))};
  auto bad = [&](const std::string& m) { return Error{fmt::format("map '{}': {}", path, m)}; };

  // Truncation: the header's page count must fit in the file.
  auto pc = prepare(db.get(), "PRAGMA page_count");
  if (!pc) return bad(pc.error());
  int step = sqlite3_step(pc->get());
  if (step != SQLITE_ROW) return bad(describe(db.get(), step));
  const auto pages = static_cast<std::uintmax_t>(sqlite3_column_int64(pc->get(), 0));
  auto ps = prepare(db.get(), "PRAGMA page_size");
  if (!ps || sqlite3_step(ps->get()) != SQLITE_ROW) return bad("cannot read the page size");
  const auto page_size = static_cast<std::uintmax_t>(sqlite3_column_int64(ps->get(), 0));
  if (pages * page_size > file_bytes)
    return bad(fmt::format("truncated file ({} bytes, the database header says {})", file_bytes,
                           pages * page_size));

  auto st = prepare(db.get(), "SELECT key, value FROM meta");
  if (!st) {
    if (st.error().find("no such table") != std::string::npos)
      return bad("not a terraloc map (SQLite file without a 'meta' table)");
    return bad(st.error());
  }
  std::string format, version;
  while ((step = sqlite3_step(st->get())) == SQLITE_ROW) {
    const auto* k = reinterpret_cast<const char*>(sqlite3_column_text(st->get(), 0));
    const auto* v = reinterpret_cast<const char*>(sqlite3_column_text(st->get(), 1));
    std::string ks = k ? k : "", vs = v ? v : "";
    if (ks == "format") format = vs;
    if (ks == "schema_version") version = vs;
    meta->emplace_back(ks, vs);
  }
  if (step != SQLITE_DONE) return bad(describe(db.get(), step));
  if (format != kMapFormat) return bad(fmt::format("not a terraloc map (meta.format = '{}')", format));
  if (version != "1" && version != std::to_string(kMapSchemaVersion))
    return bad(fmt::format("unsupported schema_version '{}' (this build reads 1 and {})", version, kMapSchemaVersion));
  return db;
}

std::string meta_value(const std::vector<std::pair<std::string, std::string>>& meta, const std::string& k) {
  for (const auto& [key, v] : meta)
    if (key == k) return v;
  return "";
}

}  // namespace

Result<std::vector<std::pair<std::string, std::string>>> read_map_meta(const std::string& path) {
  std::vector<std::pair<std::string, std::string>> meta;
  auto db = open_checked(path, &meta);
  if (!db) return Error{db.error()};
  return meta;
}

Result<AttitudeMap> load_map(const std::string& path) {
  std::vector<std::pair<std::string, std::string>> meta;
  auto dbr = open_checked(path, &meta);
  if (!dbr) return Error{dbr.error()};
  sqlite3* db = dbr->get();
  auto bad = [&](const std::string& m) { return Error{fmt::format("map '{}': {}", path, m)}; };
  auto num = [&](const char* k, double* out) {
    const std::string v = meta_value(meta, k);
    char* end = nullptr;
    *out = std::strtod(v.c_str(), &end);
    return !v.empty() && end && *end == '\0';
  };
  GeoOrigin o;
  double spacing = 0, nodes_expected = 0, segs_expected = 0;
  if (!num("origin_lat_deg", &o.lat_deg) || !num("origin_lon_deg", &o.lon_deg) ||
      !num("origin_height_m", &o.height_m) || !num("spacing_m", &spacing) ||
      !num("node_count", &nodes_expected) || !num("segment_count", &segs_expected))
    return bad("meta table lacks origin_*, spacing_m, node_count or segment_count");
  // Every number of meta within its physical range: a NaN or 500° origin
  // would turn every estimate's lat/lon into NaN or nonsense.
  struct Bound {
    const char* key;
    double value, lo, hi;
    bool integer;
  };
  for (const Bound& k : {Bound{"origin_lat_deg", o.lat_deg, -90.0, 90.0, false},
                         Bound{"origin_lon_deg", o.lon_deg, -180.0, 180.0, false},
                         Bound{"origin_height_m", o.height_m, kMinOriginHeightM, kMaxOriginHeightM, false},
                         Bound{"spacing_m", spacing, kMinSpacingM, kMaxSpacingM, false},
                         Bound{"node_count", nodes_expected, 0.0, 1e9, true},
                         Bound{"segment_count", segs_expected, 1.0, 1e9, true}})
    if (!(k.value >= k.lo && k.value <= k.hi) || (k.integer && k.value != std::floor(k.value)))
      return bad(fmt::format("meta.{} = {} is not {} in [{}, {}]", k.key, meta_value(meta, k.key),
                             k.integer ? "an integer" : "a finite number", k.lo, k.hi));

  MapBuilder b(o, spacing);
  if (meta_value(meta, "mismatch_known") == "1") {
    MismatchModel mm;
    double passes = 0;
    mm.known = true;
    if (!num("mismatch_offset_std_deg", &mm.offset_std_deg) || !num("mismatch_offset_length_m", &mm.offset_length_m) ||
        !num("mismatch_white_std_deg", &mm.white_std_deg) || !num("mismatch_white_length_m", &mm.white_length_m) ||
        !num("survey_passes", &passes) || !(passes >= 0 && passes < 1e6))
      return bad("meta.mismatch_known = 1 but mismatch_* or survey_passes is missing or not a number");
    for (const Bound& k : {Bound{"mismatch_offset_std_deg", mm.offset_std_deg, 0.0, 10.0, false},
                           Bound{"mismatch_offset_length_m", mm.offset_length_m, 1e-9, 1e6, false},
                           Bound{"mismatch_white_std_deg", mm.white_std_deg, 0.0, 10.0, false},
                           Bound{"mismatch_white_length_m", mm.white_length_m, 1e-9, 1e6, false},
                           Bound{"survey_passes", passes, 0.0, 1e6, true}})
      if (!(k.value >= k.lo && k.value <= k.hi) || (k.integer && k.value != std::floor(k.value)))
        return bad(fmt::format("meta.{} = {} is not {} in [{}, {}]", k.key, meta_value(meta, k.key),
                               k.integer ? "an integer" : "a finite number", k.lo, k.hi));
    mm.passes = static_cast<std::uint32_t>(passes);
    b.set_mismatch(mm);
  }
  {
    auto st = prepare(db, "SELECT id, east_m, north_m FROM nodes ORDER BY id");
    if (!st) return bad(st.error());
    int step = 0;
    std::int64_t expect = 0;
    while ((step = sqlite3_step(st->get())) == SQLITE_ROW) {
      if (sqlite3_column_int64(st->get(), 0) != expect++) return bad("node ids are not dense 0..n−1");
      const Eigen::Vector2d xy(sqlite3_column_double(st->get(), 1), sqlite3_column_double(st->get(), 2));
      if (!(xy.cwiseAbs().maxCoeff() <= kMaxLocalCoordM))
        return bad(fmt::format("node {}: position ({}, {}) m is not finite within ±{} m of the origin", expect - 1,
                               xy.x(), xy.y(), kMaxLocalCoordM));
      b.add_node(xy);
    }
    if (step != SQLITE_DONE) return bad(describe(db, step));
    if (static_cast<double>(expect) != nodes_expected)
      return bad(fmt::format("{} nodes stored but meta.node_count = {}", expect, nodes_expected));
  }
  auto st = prepare(db,
                    "SELECT s.id, s.start_node, s.end_node, s.length_m, s.reverse, s.name, s.polyline, "
                    "s.polyline_crc32, p.sample_count, p.samples, p.crc32, r.sample_count, r.samples, r.crc32, "
                    "v.sample_count, v.samples, v.crc32 "
                    "FROM segments s "
                    "LEFT JOIN profiles p ON p.segment_id = s.id AND p.kind = 'pitch' "
                    "LEFT JOIN profiles r ON r.segment_id = s.id AND r.kind = 'roll' "
                    "LEFT JOIN profiles v ON v.segment_id = s.id AND v.kind = 'pitch_var' ORDER BY s.id");
  if (!st) return bad(st.error());
  sqlite3_stmt* q = st->get();
  std::vector<std::pair<SegmentId, SegmentId>> reverses;
  SegmentSpec spec;
  int step = 0;
  std::int64_t expect = 0;
  // Copies a checked blob column of `elem`-byte items into out.
  auto blob = [&](int col, int crc_col, int count_col, std::size_t elem, void* out_bytes,
                  std::size_t* out_count, const char* what) -> std::string {
    const void* data = sqlite3_column_blob(q, col);
    const auto bytes = static_cast<std::size_t>(sqlite3_column_bytes(q, col));
    if (count_col >= 0 && static_cast<std::size_t>(sqlite3_column_int64(q, count_col)) * elem != bytes)
      return fmt::format("segment {} {}: blob has {} bytes, sample_count says {}", expect, what, bytes,
                         sqlite3_column_int64(q, count_col));
    if (bytes % elem != 0) return fmt::format("segment {} {}: blob size {} is not a multiple of {}", expect, what, bytes, elem);
    const auto stored = static_cast<std::uint32_t>(sqlite3_column_int64(q, crc_col));
    const std::uint32_t computed = crc32(data, bytes);
    if (stored != computed)
      return fmt::format("segment {} {}: checksum mismatch (stored CRC-32 {:08x}, computed {:08x})", expect,
                         what, stored, computed);
    *out_count = bytes / elem;
    if (bytes) std::memcpy(out_bytes, data, bytes);
    return "";
  };
  while ((step = sqlite3_step(q)) == SQLITE_ROW) {
    if (sqlite3_column_int64(q, 0) != expect) return bad("segment ids are not dense 0..n−1");
    spec.start = static_cast<NodeId>(sqlite3_column_int64(q, 1));
    spec.end = static_cast<NodeId>(sqlite3_column_int64(q, 2));
    spec.length_m = sqlite3_column_double(q, 3);
    if (sqlite3_column_type(q, 4) != SQLITE_NULL)
      reverses.emplace_back(static_cast<SegmentId>(expect), static_cast<SegmentId>(sqlite3_column_int64(q, 4)));
    const auto* name = reinterpret_cast<const char*>(sqlite3_column_text(q, 5));
    spec.name = name ? name : "";
    std::size_t count = 0;
    spec.polyline.resize(static_cast<std::size_t>(sqlite3_column_bytes(q, 6)) / sizeof(Eigen::Vector2d) + 1);
    if (auto e = blob(6, 7, -1, sizeof(Eigen::Vector2d), spec.polyline.data(), &count, "polyline"); !e.empty())
      return bad(e);
    spec.polyline.resize(count);
    for (std::size_t i = 0; i < spec.polyline.size(); ++i)
      if (!(spec.polyline[i].cwiseAbs().maxCoeff() <= kMaxLocalCoordM))
        return bad(fmt::format("segment {} polyline point {} is not finite within ±{} m of the origin", expect, i,
                               kMaxLocalCoordM));
    if (sqlite3_column_type(q, 9) == SQLITE_NULL) return bad(fmt::format("segment {} has no pitch profile", expect));
    spec.pitch_deg.resize(static_cast<std::size_t>(sqlite3_column_bytes(q, 9)) / sizeof(float) + 1);
    if (auto e = blob(9, 10, 8, sizeof(float), spec.pitch_deg.data(), &count, "pitch profile"); !e.empty())
      return bad(e);
    spec.pitch_deg.resize(count);
    spec.roll_deg.clear();
    if (sqlite3_column_type(q, 12) != SQLITE_NULL) {
      spec.roll_deg.resize(static_cast<std::size_t>(sqlite3_column_bytes(q, 12)) / sizeof(float) + 1);
      if (auto e = blob(12, 13, 11, sizeof(float), spec.roll_deg.data(), &count, "roll profile"); !e.empty())
        return bad(e);
      spec.roll_deg.resize(count);
    }
    spec.pitch_var_deg2.clear();
    if (sqlite3_column_type(q, 15) != SQLITE_NULL) {
      spec.pitch_var_deg2.resize(static_cast<std::size_t>(sqlite3_column_bytes(q, 15)) / sizeof(float) + 1);
      if (auto e = blob(15, 16, 14, sizeof(float), spec.pitch_var_deg2.data(), &count, "pitch variance"); !e.empty())
        return bad(e);
      spec.pitch_var_deg2.resize(count);
    }
    auto added = b.add_segment(spec);
    if (!added) return bad(added.error());
    ++expect;
  }
  if (step != SQLITE_DONE) return bad(describe(db, step));
  if (static_cast<double>(expect) != segs_expected)
    return bad(fmt::format("{} segments stored but meta.segment_count = {}", expect, segs_expected));
  for (const auto& [a, r] : reverses) {
    if (r >= expect) return bad(fmt::format("segment {}: reverse {} does not exist", a, r));
    if (a < r) b.pair_reverse(a, r);
  }
  auto m = b.build();
  if (!m) return bad(m.error());
  return m;
}

Result<AttitudeMap> open_map(const std::string& builtin_or_path) {
  if (builtin_or_path == "builtin") return default_map();
  return load_map(builtin_or_path);
}

}  // namespace terraloc
