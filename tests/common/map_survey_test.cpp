// Survey import tests on the two real LTI test-track drives and bad CSVs.
#include "map/survey_import.hpp"

#include <gtest/gtest.h>

#include "common/shared_data.hpp"
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>

namespace terraloc {
namespace {

const std::string kData = test_data::shared_data("lti-test-track");

TEST(SurveyImport, BothRealDrivesImportWithPlausibleLengthPitchAndGaps) {
  TERRALOC_REQUIRE_SHARED_DATA(kData, "lti-test-track");
  auto r = import_surveys({kData + "drive1.csv", kData + "drive2.csv"}, SurveyOptions{});
  ASSERT_TRUE(r.ok()) << r.error();
  const AttitudeMap& m = r->map;
  ASSERT_EQ(m.segment_count(), 2u);
  EXPECT_NEAR(m.segment(0).length_m, 560.0, 60.0);
  EXPECT_NEAR(m.segment(1).length_m, 1100.0, 110.0);
  EXPECT_NEAR(m.origin().lat_deg, 40.8631116, 1e-9);
  EXPECT_NEAR(m.origin().lon_deg, -77.8350440, 1e-9);
  for (SegmentId s = 0; s < 2; ++s) {
    for (float p : m.pitch_samples(s)) {
      ASSERT_TRUE(std::isfinite(p));
      EXPECT_LT(std::fabs(p), 4.0f);
    }
    EXPECT_FALSE(m.has_roll(s));
    EXPECT_FALSE(r->reports[s].pitch_measured);
  }
  const SurveyReport& d1 = r->reports[0];
  const SurveyReport& d2 = r->reports[1];
  EXPECT_GT(d1.dropped, 10u);  // stationary fixes at the start
  EXPECT_GE(d2.gaps.size(), 2u);
  double biggest = 0;
  for (const auto& g : d2.gaps) biggest = std::max(biggest, g.distance_m);
  EXPECT_NEAR(biggest, 330.0, 20.0);  // the 56 s dropout
  // The second drive starts on the same road, about 12 m from the first one's start.
  EXPECT_LT((m.xy(1, 0.0) - m.xy(0, 0.0)).norm(), 30.0);
}

TEST(SurveyImport, GapBeyondTheLimitIsAnError) {
  TERRALOC_REQUIRE_SHARED_DATA(kData, "lti-test-track");
  SurveyOptions o;
  o.max_gap_m = 100.0;
  auto r = import_surveys({kData + "drive2.csv"}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("exceeds the 100 m bridging limit"), std::string::npos) << r.error();
}

class BadCsv : public ::testing::Test {
 protected:
  std::string write(const std::string& text) {
    path_ = (std::filesystem::temp_directory_path() / ("terraloc_bad_" + std::to_string(::getpid()) + ".csv")).string();
    std::ofstream(path_) << text;
    return path_;
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
};

TEST_F(BadCsv, NonNumberNamesRowAndColumn) {
  auto r = import_surveys({write("t_s,lat_deg,lon_deg,elev_m\n0,40,-77,300\n0.1,40.00001,-77,abc\n")}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 2, column 'elev_m': 'abc'"), std::string::npos) << r.error();
}

TEST_F(BadCsv, MissingColumnIsNamed) {
  SurveyOptions o;
  o.columns.elev = "height";
  auto r = import_surveys({write("t_s,lat_deg,lon_deg,elev_m\n0,40,-77,300\n")}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no column 'height'"), std::string::npos) << r.error();
}

TEST_F(BadCsv, TimeGoingBackwardsAndShortRowsAreRefused) {
  auto r = import_surveys({write("t_s,lat_deg,lon_deg,elev_m\n1,40,-77,300\n0.5,40.0001,-77,300\n")}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 2, column 't_s': time goes backwards"), std::string::npos) << r.error();
  r = import_surveys({write("t_s,lat_deg,lon_deg,elev_m\n1,40,-77\n")}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 1: 3 fields, header has 4"), std::string::npos) << r.error();
}

TEST_F(BadCsv, MeasuredPitchIsUsedWhenPresent) {
  std::string text = "t_s,lat_deg,lon_deg,elev_m,pitch_deg\n";
  for (int i = 0; i < 200; ++i) text += std::to_string(0.1 * i) + "," + std::to_string(40.0 + 1e-5 * i) + ",-77,300,1.5\n";
  auto r = import_surveys({write(text)}, {});
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(r->reports[0].pitch_measured);
  EXPECT_NEAR(r->map.pitch(0, 50.0).value_deg, 1.5, 1e-6);
  EXPECT_NEAR(r->map.segment(0).length_m, 199 * 1.11, 1.0);
}

}  // namespace
}  // namespace terraloc

namespace terraloc {
namespace {

/// 200 m due north at 10 m/s, pitch 1°, except rows 50–79 (rtk_fixed 0) whose
/// attitude reads 9° (off by degrees, as a float solution's does).
std::string quality_survey() {
  std::string csv = "t_s,lat_deg,lon_deg,elev_m,pitch_deg,roll_deg,rtk_fixed\n";
  for (int k = 0; k <= 200; ++k) {
    const bool fixed = k < 50 || k >= 80;
    csv += fmt::format("{:.1f},{:.8f},-77.0,300.0,{},0.0,{}\n", 0.1 * k, 40.0 + k * 1.0 / 111030.0,
                       fixed ? 1.0 : 9.0, fixed ? 1 : 0);
  }
  return csv;
}

TEST_F(BadCsv, QualityColumnKeepsTheGeometryAndDropsTheAttitudeOfFailingRows) {
  SurveyOptions o;
  o.columns.quality = "rtk_fixed";
  auto r = import_surveys({write(quality_survey())}, o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->reports[0].dropped_quality, 30u);
  EXPECT_TRUE(r->reports[0].gaps.empty()) << "the failing rows' positions fill the stretch";
  EXPECT_NEAR(r->map.segment(0).length_m, 200.0, 1.0);
  for (float p : r->map.pitch_samples(0)) EXPECT_NEAR(p, 1.0f, 1e-4f) << "no 9° from the failing rows";
  EXPECT_TRUE(r->map.mismatch().known) << "a survey map carries the single-pass mismatch model";
  EXPECT_EQ(r->map.mismatch().passes, 1u);
  o.quality_keeps_position = false;
  auto whole = import_surveys({write(quality_survey())}, o);
  ASSERT_TRUE(whole.ok()) << whole.error();
  EXPECT_EQ(whole->reports[0].gaps.size(), 1u) << "dropped whole: a 3 s, 30 m gap bridged";
}

// The guard band: the rows next to a failing stretch keep their position but
// not their attitude (here they read 4°, as the last "fixed" rows before a
// lost fix may); with the band off their 4° reaches the map.
TEST_F(BadCsv, QualityGuardBandDropsTheAttitudeNextToAFailingStretch) {
  std::string csv = "t_s,lat_deg,lon_deg,elev_m,pitch_deg,roll_deg,rtk_fixed\n";
  for (int k = 0; k <= 200; ++k) {
    const bool fixed = k < 50 || k >= 80, next = (k >= 45 && k < 50) || (k >= 80 && k < 85);
    csv += fmt::format("{:.1f},{:.8f},-77.0,300.0,{},0.0,{}\n", 0.1 * k, 40.0 + k * 1.0 / 111030.0,
                       !fixed ? 9.0 : next ? 4.0 : 1.0, fixed ? 1 : 0);
  }
  const std::string path = write(csv);
  SurveyOptions o;
  o.columns.quality = "rtk_fixed";
  o.quality_guard_s = 0.95;  // rows 41-49 and 80-88
  auto r = import_surveys({path}, o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->reports[0].dropped_quality, 30u);
  EXPECT_EQ(r->reports[0].quality_guarded, 18u);
  EXPECT_NEAR(r->map.segment(0).length_m, 200.0, 1.0) << "their positions still count";
  for (float p : r->map.pitch_samples(0)) EXPECT_NEAR(p, 1.0f, 1e-4f) << "no 4° from the rows next to the failure";
  o.quality_guard_s = 0.0;
  auto off = import_surveys({path}, o);
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_EQ(off->reports[0].quality_guarded, 0u);
  float top = 0;
  for (float p : off->map.pitch_samples(0)) top = std::max(top, p);
  EXPECT_NEAR(top, 4.0f, 0.01f) << "without the band the 4° rows are in the map";
  o.quality_guard_s = -1.0;
  auto bad = import_surveys({path}, o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("quality_guard_s must be within [0, 60] s"), std::string::npos) << bad.error();
}

TEST_F(BadCsv, QualityColumnThatIsMissingOrNeverOneIsAnError) {
  SurveyOptions o;
  o.columns.quality = "fix_type";
  auto r = import_surveys({write(quality_survey())}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("no quality column 'fix_type'"), std::string::npos) << r.error();
  o.columns.quality = "rtk_fixed";
  std::string none = quality_survey();
  for (std::size_t p = none.find(",1\n"); p != std::string::npos; p = none.find(",1\n", p)) none.replace(p, 3, ",0\n");
  r = import_surveys({write(none)}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("fewer than 2 rows with a pitch that pass the quality column"), std::string::npos)
      << r.error();
}

/// A straight northward drive at `speed` m/s, 10 Hz, `rows` rows.
std::string straight_survey(int rows, double speed = 10.0) {
  std::string csv = "t_s,lat_deg,lon_deg,elev_m\n";
  for (int k = 0; k < rows; ++k)
    csv += fmt::format("{:.1f},{:.8f},-77.0,300.0\n", 0.1 * k, 40.0 + 0.1 * k * speed / 111030.0);
  return csv;
}

TEST_F(BadCsv, JumpsNoRoadVehicleMakesAreAnErrorNamingTheRow) {
  // Was: points jumping 25–160 m every 0.1 s were bridged as GPS gaps into a
  // 102,275 km segment and an 835 MB map, exit 0.
  std::string csv = "t_s,lat_deg,lon_deg,elev_m\n";
  double lat = 40.0;
  for (int k = 0; k < 200; ++k) {
    lat += (25.0 + (k * 37) % 136) / 111030.0;
    csv += fmt::format("{:.1f},{:.8f},-77.0,300.0\n", 0.1 * k, lat);
  }
  auto r = import_surveys({write(csv)}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 2: position jumps "), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("m/s; a road vehicle reaches at most 15.0 m: 100 m/s plus 5 m of GPS error)"),
            std::string::npos)
      << r.error();
}

TEST_F(BadCsv, GapAVehicleCouldDriveIsStillBridged) {
  // 20 m/s with a 10 s dropout: 200 m, within reach (100 m/s · 10 s).
  std::string csv = "t_s,lat_deg,lon_deg,elev_m\n";
  for (int k = 0; k < 300; ++k) {
    if (k >= 100 && k < 200) continue;
    csv += fmt::format("{:.1f},{:.8f},-77.0,300.0\n", 0.1 * k, 40.0 + 2.0 * k / 111030.0);
  }
  auto r = import_surveys({write(csv)}, {});
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->reports[0].gaps.size(), 1u);
  EXPECT_NEAR(r->reports[0].gaps[0].distance_m, 202.0, 1.0);
}

TEST_F(BadCsv, DriveBeyondTheLengthLimitIsRefused) {
  SurveyOptions o;
  o.max_length_m = 100.0;
  auto r = import_surveys({write(straight_survey(200))}, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("the drive is 0.2 km long, beyond the 0.1 km limit"), std::string::npos) << r.error();
  EXPECT_TRUE(import_surveys({write(straight_survey(200))}, {}).ok());
}

TEST_F(BadCsv, ValuesBeyondTheirPhysicalBoundNameTheRowAndColumn) {
  std::string csv = straight_survey(20);
  csv.replace(csv.find(",300.0\n", csv.find("0.5,")), 7, ",1e6\n");
  auto r = import_surveys({write(csv)}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 6, column 'elev_m': elevation 1000000 m is outside [-1000, 10000] m"),
            std::string::npos)
      << r.error();
  auto t = import_surveys({write("t_s,lat_deg,lon_deg,elev_m,pitch_deg\n0,40,-77,300,1\n1e300,40.0001,-77,300,1\n")}, {});
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.error().find("row 2, column 't_s': time 1e+300 s is beyond"), std::string::npos) << t.error();
  auto p = import_surveys({write("t_s,lat_deg,lon_deg,elev_m,pitch_deg\n0,40,-77,300,1\n1,40.0001,-77,300,95\n")}, {});
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("row 2, column 'pitch_deg': 95° is not an attitude"), std::string::npos) << p.error();
}

TEST_F(BadCsv, LeadingByteOrderMarkIsDropped) {
  // Was: "header has no column 't_s' (columns: \xEF\xBB\xBFt_s,...)".
  auto r = import_surveys({write("\xEF\xBB\xBF" + straight_survey(50))}, {});
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_NEAR(r->map.segment(0).length_m, 49.0, 0.5);
}

TEST_F(BadCsv, LongFieldsAreQuotedShortAndLongLinesRefused) {
  std::string csv = straight_survey(20);
  csv.replace(csv.find(",300.0\n", csv.find("0.5,")), 7, "," + std::string(3000, '9') + "x\n");
  auto r = import_surveys({write(csv)}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("row 6, column 'elev_m': '9999"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("…' (3001 bytes) is not a finite number"), std::string::npos) << r.error();
  EXPECT_LT(r.error().size(), 300u);
  std::string huge = straight_survey(20);
  huge.insert(huge.find("0.5,"), std::string(3u << 20, ' ') + "\n");
  auto h = import_surveys({write(huge)}, {});
  ASSERT_FALSE(h.ok());
  EXPECT_NE(h.error().find(": line 7: longer than the 1048576-byte line limit"), std::string::npos) << h.error();
  EXPECT_LT(h.error().size(), 300u);
}

TEST_F(BadCsv, WhatIsNotARegularFileIsRefused) {
  auto r = import_surveys({"/dev/zero"}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "/dev/zero: not a regular file (a character device); give a file of the format");
}

}  // namespace
}  // namespace terraloc
