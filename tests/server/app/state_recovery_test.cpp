// State database recovery without DDS: a bad file stops the start unless it
// may be moved aside, a file in use is never moved, saved sessions come back
// through `keep` and `adopt`.
#include "app/state_recovery.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "map/synth_network.hpp"
#include "session/session_snapshot.hpp"

namespace terraloc::service {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap m = default_map();
  return m;
}

std::string temp_path(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() /
                 ("terraloc-recovery-test-" + std::to_string(getpid()) + "-" + name);
  for (const char* s : {"", "-wal", "-shm"}) std::filesystem::remove(p.string() + s);
  return p.string();
}

StateOptions at(const std::string& path, bool move_aside = false) {
  StateOptions o;
  o.path = path;
  o.move_aside_bad_file = move_aside;
  return o;
}

void remove_moved_aside(const std::string& path) {
  const auto dir = std::filesystem::path(path).parent_path();
  const std::string stem = std::filesystem::path(path).filename().string() + ".bad-";
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().filename().string().rfind(stem, 0) == 0) std::filesystem::remove(e.path());
}

TEST(StateRecovery, NoPathIsOff) {
  EXPECT_EQ(*check_state_store(StateOptions{}), "off");
  auto st = open_state_store(StateOptions{});
  ASSERT_TRUE(st.ok());
  EXPECT_EQ(*st, nullptr);
}

TEST(StateRecovery, GarbageStopsTheStartAndSaysHowToMoveItAside) {
  const std::string path = temp_path("garbage.db");
  std::ofstream(path) << std::string(8192, 'x');
  auto checked = check_state_store(at(path));
  ASSERT_FALSE(checked.ok());
  auto st = open_state_store(at(path));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find("--state-move-aside"), std::string::npos) << st.error();
  EXPECT_EQ(std::filesystem::file_size(path), 8192u);  // untouched
  std::filesystem::remove(path);
}

TEST(StateRecovery, GarbageIsMovedAsideWhenAllowedAndAFreshFileOpened) {
  const std::string path = temp_path("aside.db");
  std::ofstream(path) << std::string(8192, 'x');
  auto checked = check_state_store(at(path, true));
  ASSERT_TRUE(checked.ok()) << checked.error();
  EXPECT_NE(checked->find("bad: moved aside at start"), std::string::npos) << *checked;
  auto st = open_state_store(at(path, true));
  ASSERT_TRUE(st.ok()) << st.error();
  ASSERT_NE(*st, nullptr);
  EXPECT_EQ((*st)->row_count(), 0u);
  st = Error{"closed"};
  remove_moved_aside(path);
  std::filesystem::remove(path);
}

TEST(StateRecovery, FileInUseIsNeverMovedAside) {
  const std::string path = temp_path("inuse.db");
  auto first = open_state_store(at(path));
  ASSERT_TRUE(first.ok()) << first.error();
  auto second = open_state_store(at(path, true));
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find(kStateInUse), std::string::npos) << second.error();
  EXPECT_NE(second.error().find("is another terraloc-server running on it?"), std::string::npos);
  EXPECT_FALSE(check_state_store(at(path, true)).ok());
}

TEST(StateRecovery, DirectoryIsRefusedEvenWithMoveAside) {
  const std::string dir = temp_path("dir");
  std::filesystem::create_directory(dir);
  auto st = open_state_store(at(dir, true));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.error().find(kStateNotAFile), std::string::npos) << st.error();
  EXPECT_TRUE(std::filesystem::is_directory(dir));
  std::filesystem::remove(dir);
}

TEST(StateRecovery, SavedSessionsGoThroughKeepAndAdopt) {
  const std::string path = temp_path("restore.db");
  auto st = open_state_store(at(path));
  ASSERT_TRUE(st.ok()) << st.error();
  std::vector<SessionSnapshot> snaps;
  std::vector<std::vector<std::uint8_t>> blobs;
  for (const char* id : {"keep-1", "keep-2", "elsewhere"}) {
    ControlMsg o;
    o.vehicle_id = id;
    o.sensor_profile = "HG1700";
    o.hint = PositionHint{0, 5.0, 2.0, 10.0, 1.0};
    auto v = VehicleSession::open(test_map(), SensorCatalog::builtin(), SessionDefaults{}, o);
    ASSERT_TRUE(v.ok()) << v.error();
    snaps.push_back((*v)->snapshot());
    blobs.push_back(encode_session_snapshot(snaps.back()));
  }
  ASSERT_TRUE((*st)->write(snaps, blobs, {}).ok());
  std::vector<std::string> adopted;
  auto r = restore_saved_sessions(
      **st, test_map(), InputPolicy{},
      [](VehicleSession& v) { return v.open_message().vehicle_id != "elsewhere"; },
      [&](std::unique_ptr<VehicleSession> v) {
        adopted.push_back(v->open_message().vehicle_id);
        return adopted.size() == 1;  // the second is not taken
      });
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->saved, 3u);
  EXPECT_EQ(r->bad_rows, 0u);
  EXPECT_EQ(r->elsewhere, 1u);
  EXPECT_EQ(r->adopted, 1u);
  EXPECT_EQ(adopted.size(), 2u);
}

}  // namespace
}  // namespace terraloc::service
