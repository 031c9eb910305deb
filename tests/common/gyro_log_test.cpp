// Gyro log CSV reader: a good log parses; each kind of bad input is reported
// with the row (file line) and column.
#include "io/gyro_log.hpp"

#include <gtest/gtest.h>

#include <sstream>
#include <string>

namespace terraloc::io {
namespace {

std::string good_log(int rows, double dt = 0.01) {
  std::ostringstream s;
  s << "# terraloc imu simulate: test\n" << "t_s,rate_dps,attitude_deg\n";
  for (int i = 0; i < rows; ++i) s << i * dt << "," << 0.001 * i << "," << -0.5 * i << "\n";
  return s.str();
}

Result<GyroLog> parse(const std::string& text, GyroLogOptions opt = {}) {
  std::istringstream in(text);
  return parse_gyro_log(in, opt);
}

void expect_error(const Result<GyroLog>& r, const std::string& a, const std::string& b = "") {
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find(a), std::string::npos) << r.error();
  if (!b.empty()) {
    EXPECT_NE(r.error().find(b), std::string::npos) << r.error();
  }
  EXPECT_EQ(r.error().find('\n'), std::string::npos) << "one line: " << r.error();
}

TEST(GyroLog, ParsesRateAndDerivesDtSkippingComments) {
  std::string text = good_log(50);
  text.insert(text.find("0.1,"), "# a comment in the middle\n\n");
  auto r = parse(text);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->values.size(), 50u);
  EXPECT_NEAR(r->dt_s, 0.01, 1e-12);
  EXPECT_DOUBLE_EQ(r->values[7], 0.007);
}

TEST(GyroLog, ColumnAndRateOverride) {
  GyroLogOptions o;
  o.column = "attitude_deg";
  o.rate_hz = 50.0;
  auto r = parse(good_log(20), o);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_DOUBLE_EQ(r->values[3], -1.5);
  EXPECT_DOUBLE_EQ(r->dt_s, 0.02);
}

TEST(GyroLog, MissingColumnNamesItAndTheHeader) {
  GyroLogOptions o;
  o.column = "gyro_z";
  expect_error(parse(good_log(20), o), "missing column 'gyro_z'", "t_s, rate_dps, attitude_deg");
}

TEST(GyroLog, MissingTimeWithoutRateIsAnError) {
  expect_error(parse("rate_dps\n1\n2\n3\n4\n5\n6\n7\n8\n9\n10\n11\n"), "missing column 't_s'", "--rate");
}

TEST(GyroLog, NonNumericValueNamesRowAndColumn) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,0.005"), 10, "0.05,abc");  // data row 6 = file line 8
  expect_error(parse(text), "row 8, column rate_dps", "'abc'");
}

TEST(GyroLog, NanIsRejected) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,0.005"), 10, "0.05,nan");
  expect_error(parse(text), "row 8, column rate_dps");
}

TEST(GyroLog, TimeGoingBackwardsNamesTheRow) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,"), 5, "0.03,");  // line 8 repeats an earlier time
  expect_error(parse(text), "row 8, column t_s", "not after");
}

TEST(GyroLog, NonUniformSamplingNamesTheRow) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,"), 5, "0.052,");  // one step of 0.012 s, the next 0.008 s
  expect_error(parse(text), "row 8, column t_s", "non-uniform");
}

TEST(GyroLog, WrongFieldCountNamesTheRow) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,"), 5, "0.05,1,");
  expect_error(parse(text), "row 8", "expected 3 fields");
}

TEST(GyroLog, TooShortLog) { expect_error(parse(good_log(5)), "too short", "5 data rows"); }

TEST(GyroLog, EmptyFileHasNoHeader) { expect_error(parse("# only a comment\n"), "no header"); }

}  // namespace
}  // namespace terraloc::io
