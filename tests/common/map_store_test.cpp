// Tests of the SQLite map file: exact round trip and refusal of bad files.
#include "map/map_builder.hpp"
#include "map/map_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sqlite3.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <fmt/format.h>

#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"

namespace terraloc {
namespace {

namespace fs = std::filesystem;

class MapStore : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("terraloc_map_store_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  void sql(const std::string& file, const std::string& statement) {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(file.c_str(), &db), SQLITE_OK);
    char* err = nullptr;
    EXPECT_EQ(sqlite3_exec(db, statement.c_str(), nullptr, nullptr, &err), SQLITE_OK) << (err ? err : "");
    sqlite3_free(err);
    sqlite3_close(db);
  }
  std::string saved_default() {
    const std::string p = path("default.db");
    auto r = save_map(default_map(), p);
    EXPECT_TRUE(r.ok()) << r.error();
    return p;
  }
  fs::path dir_;
};

void expect_identical(const AttitudeMap& a, const AttitudeMap& b) {
  ASSERT_EQ(a.node_count(), b.node_count());
  ASSERT_EQ(a.segment_count(), b.segment_count());
  EXPECT_EQ(std::memcmp(&a.origin(), &b.origin(), sizeof(GeoOrigin)), 0);
  EXPECT_EQ(a.total_length_m(), b.total_length_m());
  for (NodeId n = 0; n < a.node_count(); ++n) {
    EXPECT_EQ(a.node_xy(n), b.node_xy(n));
    EXPECT_EQ(a.outgoing(n), b.outgoing(n));
  }
  for (SegmentId i = 0; i < a.segment_count(); ++i) {
    const Segment &x = a.segment(i), &y = b.segment(i);
    EXPECT_EQ(x.start, y.start);
    EXPECT_EQ(x.end, y.end);
    EXPECT_EQ(x.reverse, y.reverse);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(std::memcmp(&x.length_m, &y.length_m, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&x.spacing_m, &y.spacing_m, sizeof(double)), 0);
    const auto pa = a.pitch_samples(i), pb = b.pitch_samples(i);
    ASSERT_EQ(pa.size(), pb.size());
    EXPECT_EQ(std::memcmp(pa.data(), pb.data(), pa.size_bytes()), 0) << "segment " << i;
    const auto ra = a.roll_samples(i), rb = b.roll_samples(i);
    ASSERT_EQ(ra.size(), rb.size());
    if (!ra.empty()) {
      EXPECT_EQ(std::memcmp(ra.data(), rb.data(), ra.size_bytes()), 0);
    }
    const auto la = a.polyline(i), lb = b.polyline(i);
    ASSERT_EQ(la.size(), lb.size());
    EXPECT_EQ(std::memcmp(la.data(), lb.data(), la.size_bytes()), 0);
    EXPECT_EQ(a.pitch_box_mean(i, 17.3, 9.0), b.pitch_box_mean(i, 17.3, 9.0));
  }
}

TEST_F(MapStore, SaveThenLoadIsBitIdentical) {
  const AttitudeMap m = default_map();
  ASSERT_TRUE(save_map(m, path("a.db")).ok());
  auto back = load_map(path("a.db"));
  ASSERT_TRUE(back.ok()) << back.error();
  expect_identical(m, *back);
}

TEST_F(MapStore, OneWayLoopWithoutRollRoundTrips) {
  NetworkOptions o;
  o.kind = NetworkKind::Loop;
  o.loop_length_m = 800;
  auto m = synth_network(o);
  ASSERT_TRUE(m.ok()) << m.error();
  ASSERT_TRUE(save_map(*m, path("loop.db")).ok());
  auto back = load_map(path("loop.db"));
  ASSERT_TRUE(back.ok()) << back.error();
  expect_identical(*m, *back);
  EXPECT_FALSE(back->has_roll(0));
}

TEST_F(MapStore, MissingFileIsRefused) {
  auto r = load_map(path("nope.db"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no such file"), std::string::npos) << r.error();
}

TEST_F(MapStore, NonSqliteFileIsRefused) {
  std::ofstream(path("junk.db")) << std::string(4096, 'x');
  auto r = load_map(path("junk.db"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not an SQLite database"), std::string::npos) << r.error();
}

TEST_F(MapStore, TruncatedFileIsRefused) {
  const std::string p = saved_default();
  fs::resize_file(p, fs::file_size(p) / 2);
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("truncated"), std::string::npos) << r.error();
}

TEST_F(MapStore, SqliteFileOfAnotherApplicationIsRefused) {
  sql(path("other.db"), "CREATE TABLE customers(id INTEGER, name TEXT)");
  auto r = load_map(path("other.db"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not a terraloc map"), std::string::npos) << r.error();
  sql(path("other2.db"), "CREATE TABLE meta(key TEXT, value TEXT); INSERT INTO meta VALUES('format','gpx')");
  r = load_map(path("other2.db"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("meta.format = 'gpx'"), std::string::npos) << r.error();
}

TEST_F(MapStore, WrongSchemaVersionIsRefused) {
  const std::string p = saved_default();
  sql(p, "UPDATE meta SET value = '3' WHERE key = 'schema_version'");
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("unsupported schema_version '3'"), std::string::npos) << r.error();
}

TEST_F(MapStore, SchemaVersion1FilesStillLoad) {
  // A version-1 file: no mismatch keys, no 'pitch_var' profiles.
  const std::string p = saved_default();
  sql(p, "UPDATE meta SET value = '1' WHERE key = 'schema_version'; DELETE FROM meta WHERE key LIKE 'mismatch_%' "
         "OR key = 'survey_passes'");
  auto r = load_map(p);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_FALSE(r->mismatch().known);
  EXPECT_FALSE(r->has_pitch_variance(0));
}

TEST_F(MapStore, PitchVarianceAndMismatchModelRoundTrip) {
  MapBuilder b(GeoOrigin{40.4, -79.9, 200.0}, 1.0);
  const NodeId n0 = b.add_node({0, 0}), n1 = b.add_node({10, 0});
  SegmentSpec spec{n0, n1, {{0, 0}, {10, 0}}, {0.f, 1.f, 2.f}, {}, "road", 0.0, {0.01f, 0.04f, 0.09f}};
  ASSERT_TRUE(b.add_segment(spec).ok());
  b.set_mismatch(MismatchModel{true, 0.2, 300.0, 0.25, 50.0, 3});
  auto m = b.build();
  ASSERT_TRUE(m.ok()) << m.error();
  ASSERT_TRUE(save_map(*m, path("var.db")).ok());
  auto r = load_map(path("var.db"));
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_TRUE(r->has_pitch_variance(0));
  EXPECT_NEAR(r->pitch_variance(0, 7.5), 0.065, 1e-6);  // halfway between 0.04 and 0.09
  EXPECT_TRUE(r->mismatch().known);
  EXPECT_DOUBLE_EQ(r->mismatch().offset_std_deg, 0.2);
  EXPECT_DOUBLE_EQ(r->mismatch().white_length_m, 50.0);
  EXPECT_EQ(r->mismatch().passes, 3u);
}

TEST_F(MapStore, BadPitchVarianceAndMismatchModelAreRefused) {
  MapBuilder b(GeoOrigin{}, 1.0);
  const NodeId n0 = b.add_node({0, 0}), n1 = b.add_node({10, 0});
  SegmentSpec spec{n0, n1, {{0, 0}, {10, 0}}, {0.f, 1.f}, {}, "road", 0.0, {0.01f, -1.f}};
  auto added = b.add_segment(spec);
  ASSERT_FALSE(added.ok());
  EXPECT_NE(added.error().find("pitch variance sample 1"), std::string::npos) << added.error();
  spec.pitch_var_deg2 = {0.01f, 0.02f};
  ASSERT_TRUE(b.add_segment(spec).ok());
  b.set_mismatch(MismatchModel{true, NAN, 300.0, 0.25, 50.0, 1});
  auto m = b.build();
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("mismatch model"), std::string::npos) << m.error();
}

TEST_F(MapStore, ChecksumMismatchIsRefused) {
  const std::string p = saved_default();
  // Overwrite one float of segment 5's pitch blob in place (same size, old CRC).
  sql(p, "UPDATE profiles SET samples = zeroblob(4) || substr(samples, 5) WHERE segment_id = 5 AND kind = 'pitch'");
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("segment 5 pitch profile: checksum mismatch"), std::string::npos) << r.error();
}

TEST_F(MapStore, MissingRowsAreRefused) {
  const std::string p = saved_default();
  sql(p, "DELETE FROM profiles WHERE segment_id = 47; DELETE FROM segments WHERE id = 47");
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("meta.segment_count"), std::string::npos) << r.error();
}

TEST_F(MapStore, MetaNumbersOutOfTheirRangeAreRefusedNamingTheKey) {
  // Was: an origin of nan or 500° loaded everywhere and every estimate's lat/lon was NaN.
  struct Case {
    const char* key;
    const char* value;
  };
  for (const Case& c : {Case{"origin_lat_deg", "nan"}, Case{"origin_lat_deg", "500"}, Case{"origin_lon_deg", "-inf"},
                        Case{"origin_lon_deg", "180.5"}, Case{"origin_height_m", "1e300"}, Case{"spacing_m", "0"},
                        Case{"spacing_m", "nan"}, Case{"node_count", "2.5"}, Case{"segment_count", "-1"}}) {
    const std::string p = saved_default();
    sql(p, fmt::format("UPDATE meta SET value = '{}' WHERE key = '{}'", c.value, c.key));
    auto r = load_map(p);
    ASSERT_FALSE(r.ok()) << c.key << " = " << c.value;
    EXPECT_NE(r.error().find(fmt::format("meta.{} = {} is not", c.key, c.value)), std::string::npos) << r.error();
  }
}

TEST_F(MapStore, MismatchNumbersOutOfRangeAreRefusedNamingTheKey) {
  const std::string p = saved_default();
  sql(p, "INSERT OR REPLACE INTO meta(key, value) VALUES('mismatch_known', '1'), ('mismatch_offset_std_deg', 'nan'), "
         "('mismatch_offset_length_m', '300'), ('mismatch_white_std_deg', '0.25'), ('mismatch_white_length_m', '50'), "
         "('survey_passes', '1')");
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("meta.mismatch_offset_std_deg = nan is not a finite number"), std::string::npos)
      << r.error();
}

TEST_F(MapStore, NonFiniteNodeIsRefused) {
  const std::string p = saved_default();
  sql(p, "UPDATE nodes SET east_m = 1e300 WHERE id = 3");
  auto r = load_map(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("node 3: position (1e+300"), std::string::npos) << r.error();
}

TEST_F(MapStore, DirectoryIsNotAMap) {
  auto r = load_map(dir_.string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find(": not a regular file (a directory)"), std::string::npos) << r.error();
  auto z = load_map("/dev/zero");
  ASSERT_FALSE(z.ok());
  EXPECT_EQ(z.error(), "map /dev/zero: not a regular file (a character device); give a file of the format");
}

TEST_F(MapStore, PerturbedMapSavesAndLoads) {
  auto t = perturbed_map(default_map(), PerturbOptions{}, 3);
  ASSERT_TRUE(t.ok()) << t.error();
  ASSERT_TRUE(save_map(*t, path("t.db")).ok());
  auto back = load_map(path("t.db"));
  ASSERT_TRUE(back.ok()) << back.error();
  expect_identical(*t, *back);
}

}  // namespace
}  // namespace terraloc
