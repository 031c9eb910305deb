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

TEST(GyroLog, DevZeroIsRefusedAsNotARegularFile) {
  // Was: 10 GB of memory in 10 s reading one endless line, then "no header row".
  auto r = read_gyro_log("/dev/zero", {});
  expect_error(r, "/dev/zero: not a regular file (a character device)");
}

TEST(GyroLog, EndlessLineStopsAtTheLineLimit) {
  expect_error(parse(std::string(3u << 20, '\0')), "line 1: longer than the 1048576-byte line limit");
}

TEST(GyroLog, HugeRatesAreOutOfBoundNotNaN) {
  // Was: ±1e200 °/s read fine and the analysis printed N = -nan, exit 0.
  std::string text = good_log(20);
  text.replace(text.find("0.05,0.005"), 10, "0.05,-1e200");
  expect_error(parse(text), "row 8, column rate_dps: -1e+200 is beyond ±10000 °/s");
  // The bound of a rate column is 1e4 °/s; an angle column may hold more.
  text = good_log(20);
  text.replace(text.find("0.05,0.005"), 10, "0.05,9999.5");
  EXPECT_TRUE(parse(text).ok());
  GyroLogOptions angle;
  angle.column = "attitude_deg";
  text = good_log(20);
  text.replace(text.find(",-3.5\n"), 6, ",-2e6\n");
  expect_error(parse(text, angle), "column attitude_deg: -2000000 is beyond ±1000000");
}

TEST(GyroLog, TimeBeyondItsBoundAndRatesBeyondAMegahertz) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,"), 5, "1e300,");
  expect_error(parse(text), "row 8, column t_s: time 1e+300 s is beyond ±1e10 s");
  GyroLogOptions fast;
  fast.rate_hz = 1e7;
  expect_error(parse(good_log(20), fast), "rate must be <= 1e6 Hz");
}

TEST(GyroLog, LeadingByteOrderMarkIsDropped) {
  // Was: "missing column 't_s' (header has: \xEF\xBB\xBFt_s, ...)".
  auto r = parse("\xEF\xBB\xBF" + good_log(20).substr(good_log(20).find("t_s")));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->values.size(), 20u);
}

TEST(GyroLog, LongBadValueIsQuotedShort) {
  std::string text = good_log(20);
  text.replace(text.find("0.05,0.005"), 10, "0.05," + std::string(3000, 'x'));
  auto r = parse(text);
  expect_error(r, "row 8, column rate_dps: not a finite number: 'xxx", "…' (3000 bytes)");
  EXPECT_LT(r.error().size(), 200u) << r.error();
}

}  // namespace
}  // namespace terraloc::io
