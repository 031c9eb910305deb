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
                        Case{"t_s,pitch_deg\n\n", "no samples"}}) {
    auto r = parse(c.text);
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.error().find(c.expect), std::string::npos) << r.error();
  }
}

}  // namespace
}  // namespace terraloc::io
