// Tests of the attitude log reader (terraloc replay input): columns in any
// order, empty fields as NaN, and errors that name the line.
#include "io/attitude_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

namespace terraloc::io {
namespace {

Result<std::vector<AttitudeLogRow>> parse(const std::string& text) {
  std::istringstream in(text);
  return parse_attitude_log(in);
}

TEST(AttitudeLog, ColumnsInAnyOrderAndEmptyFieldsAreNaN) {
  auto r = parse("speed_mps,pitch_deg,t_s\r\n8.5,0.25,10.0\r\n,+1e-1,10.01\r\n");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->size(), 2u);
  EXPECT_DOUBLE_EQ((*r)[0].t_s, 10.0);
  EXPECT_DOUBLE_EQ((*r)[0].pitch_deg, 0.25);
  EXPECT_DOUBLE_EQ((*r)[0].speed_mps, 8.5);
  EXPECT_TRUE(std::isnan((*r)[0].roll_deg));
  EXPECT_TRUE(std::isnan((*r)[1].speed_mps));
  EXPECT_DOUBLE_EQ((*r)[1].pitch_deg, 0.1);
}

TEST(AttitudeLog, ErrorsNameTheLine) {
  struct Case { const char* text; const char* expect; };
  for (const Case& c : {Case{"", "empty file"}, Case{"t_s,roll_deg\n1,2\n", "need columns t_s and pitch_deg"},
                        Case{"t_s,pitch_deg\n1,2\n2,3,4\n", "line 3: 3 fields, header has 2"},
                        Case{"t_s,pitch_deg\n1,abc\n", "line 2: 'abc' is not a number"},
                        Case{"t_s,pitch_deg\nnan,1\n", "line 2: t_s must be a finite number"},
                        Case{"t_s,pitch_deg\n1,0\n1,0\n", "line 3: t_s 1 is not after"},
                        Case{"t_s,pitch_deg\n\n", "no samples"},
                        // Bounds: ±inf or beyond a physical value is refused; NaN stays "absent".
                        Case{"t_s,pitch_deg\n1,inf\n", "line 2, column pitch_deg: inf is beyond ±90°"},
                        Case{"t_s,pitch_deg,roll_deg\n1,0,-91\n", "line 2, column roll_deg: -91 is beyond ±90°"},
                        Case{"t_s,pitch_deg,speed_mps\n1,0,1e200\n", "column speed_mps: 1e+200 is beyond ±100 m/s"},
                        Case{"t_s,pitch_deg,yaw_deg\n1,0,-1e300\n", "column yaw_deg: -1e+300 is beyond"},
                        Case{"t_s,pitch_deg\n1e300,0\n", "line 2: t_s must be a finite number within ±1e10 s"}}) {
    auto r = parse(c.text);
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.error().find(c.expect), std::string::npos) << r.error();
  }
}

TEST(AttitudeLog, NanFieldsStayAbsent) {
  auto r = parse("t_s,pitch_deg,speed_mps\n1,nan,\n2,0.5,nan\n");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_TRUE(std::isnan((*r)[0].pitch_deg));
}

TEST(AttitudeLog, LeadingByteOrderMarkIsDropped) {
  auto r = parse("\xEF\xBB\xBFt_s,pitch_deg\r\n1,0.5\r\n");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_DOUBLE_EQ((*r)[0].pitch_deg, 0.5);
}

TEST(AttitudeLog, LongValuesAreQuotedShortAndLinesBounded) {
  auto r = parse("t_s,pitch_deg\n1," + std::string(4000, 'q') + "\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("line 2: 'qqq"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("…' (4000 bytes) is not a number"), std::string::npos) << r.error();
  EXPECT_LT(r.error().size(), 200u);
  auto big = parse("t_s,pitch_deg\n1," + std::string(2u << 20, '5') + "\n");
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.error(), "line 2: longer than the 1048576-byte line limit");
}

TEST(AttitudeLog, ReadRefusesWhatIsNotARegularFile) {
  auto r = read_attitude_log("/dev/zero", {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().find("/dev/zero: not a regular file"), 0u) << r.error();
  auto d = read_attitude_log("/tmp", {});
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("(a directory)"), std::string::npos) << d.error();
}

}  // namespace
}  // namespace terraloc::io
