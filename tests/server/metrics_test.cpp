// Tests of the server counters and their Prometheus text exposition.
#include "session/metrics.hpp"
#include "core/proc_stats.hpp"

#include <gtest/gtest.h>

#include <time.h>

#include <cmath>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace terraloc::service {
namespace {

bool has_line(const std::string& text, const std::string& line) {
  std::istringstream is(text);
  for (std::string l; std::getline(is, l);)
    if (l == line) return true;
  return false;
}

TEST(MetricsFormat, CountersCarryTotalSuffixLabelsAndTypes) {
  MetricsSnapshot m;
  m.samples = {7, 2, 1};
  m.rejected[static_cast<std::size_t>(RejectReason::kNonFinitePitch)] = 1;
  m.estimates_published = 10;
  m.sessions_by_status = {0, 3, 1, 0};
  const std::string t = format_prometheus(m);
  EXPECT_TRUE(has_line(t, "# TYPE terraloc_samples_total counter"));
  EXPECT_TRUE(has_line(t, "terraloc_samples_total{verdict=\"accepted\"} 7"));
  EXPECT_TRUE(has_line(t, "terraloc_samples_total{verdict=\"rejected\"} 1"));
  EXPECT_TRUE(has_line(t, "terraloc_samples_rejected_total{reason=\"non_finite_pitch\"} 1"));
  EXPECT_TRUE(has_line(t, "terraloc_estimates_published_total 10"));
  EXPECT_TRUE(has_line(t, "terraloc_sessions_active{status=\"tracking\"} 3"));
  EXPECT_TRUE(has_line(t, "# TYPE terraloc_sample_processing_seconds histogram"));
  EXPECT_TRUE(has_line(t, "# TYPE process_resident_memory_bytes gauge"));
}

TEST(MetricsFormat, ShardCountersOnlyWhenSharded) {
  MetricsSnapshot m;
  EXPECT_EQ(format_prometheus(m).find("terraloc_handovers_total"), std::string::npos);
  m.sharded = true;
  m.handovers_out = 3;
  m.handovers_in = 2;
  m.forwarded = 7;
  m.regions_served = {0, 2};
  const std::string t = format_prometheus(m);
  EXPECT_NE(t.find("terraloc_handovers_total{direction=\"out\"} 3\n"), std::string::npos) << t;
  EXPECT_NE(t.find("terraloc_handovers_total{direction=\"in\"} 2\n"), std::string::npos);
  EXPECT_NE(t.find("terraloc_samples_forwarded_total 7\n"), std::string::npos);
  EXPECT_NE(t.find("terraloc_region_served{region=\"0\"} 1\n"), std::string::npos);
  EXPECT_NE(t.find("terraloc_region_served{region=\"2\"} 1\n"), std::string::npos);
  EXPECT_EQ(t.find("terraloc_region_served{region=\"1\"}"), std::string::npos);
}

TEST(MetricsFormat, HistogramBucketsAreCumulativeAndEndAtCount) {
  ServerMetrics live;
  live.observe_latency(5e-6);  // first bucket
  live.observe_latency(3e-4);  // le=5e-4
  live.observe_latency(10.0);  // +Inf only
  const std::string t = format_prometheus(live.snapshot());
  EXPECT_TRUE(has_line(t, "terraloc_sample_processing_seconds_bucket{le=\"1e-05\"} 1")) << t;
  EXPECT_TRUE(has_line(t, "terraloc_sample_processing_seconds_bucket{le=\"0.25\"} 2"));
  EXPECT_TRUE(has_line(t, "terraloc_sample_processing_seconds_bucket{le=\"+Inf\"} 3"));
  EXPECT_TRUE(has_line(t, "terraloc_sample_processing_seconds_count 3"));
}

TEST(ServerMetrics, ConcurrentIncrementsAreNotLost) {
  ServerMetrics live;
  std::vector<std::thread> ts;
  for (int k = 0; k < 4; ++k)
    ts.emplace_back([&] {
      for (int i = 0; i < 10000; ++i) live.count_sample(MetricVerdict::kAccepted);
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(live.snapshot().samples[0], 40000u);
}

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

TEST(ProcessStats, ReportsResidentMemoryAndItsPeak) {
  const auto p = read_proc();
  ASSERT_TRUE(p.has_value());
  EXPECT_GT(p->rss_kb, 100.0);
  EXPECT_GE(p->hwm_kb, p->rss_kb);
  EXPECT_FALSE(read_proc(999999999).has_value());  // no such process
}

// The parse on constructed input: a command name with spaces and ')', ticks
// to seconds, the status lines; malformed lines refused.
TEST(ProcessStats, ParsesStatAndStatusLines) {
  const std::string stat = "4242 (a) b (c)) S 1 2 3 4 5 6 7 8 9 10 250 150 0 0 20 0";
  const auto p = parse_proc(stat, "Name:\tx\nVmHWM:\t  2048 kB\nVmRSS:\t  1024 kB\n", 100.0);
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->cpu_s, 4.0);
  EXPECT_DOUBLE_EQ(p->rss_kb, 1024.0);
  EXPECT_DOUBLE_EQ(p->hwm_kb, 2048.0);
  EXPECT_FALSE(parse_proc("4242 no-parenthesis S 1 2", "", 100.0).has_value());
  EXPECT_FALSE(parse_proc("4242 (a) S 1 2 3", "", 100.0).has_value());  // ends before utime
  EXPECT_FALSE(parse_proc("4242 (a) S 1 2 3 4 5 6 7 8 9 10 x 150", "", 100.0).has_value());
}

// The CPU reading follows the process's CPU clock: after burning 0.3 s of
// CPU (measured by CLOCK_PROCESS_CPUTIME_ID, so wall time and machine load do
// not matter) it has grown by that much, to within the 10 ms clock tick of
// /proc/self/stat and the time of the readings themselves.
TEST(ProcessStats, CpuSecondsGrowWithTheCpuBurned) {
  const double cpu0 = read_proc().value().cpu_s;
  const double c0 = process_cpu_s();
  volatile double sink = 0.0;
  while (process_cpu_s() - c0 < 0.3)
    for (int i = 0; i < 100000; ++i) sink = sink + std::sqrt(static_cast<double>(i));
  const double burned = process_cpu_s() - c0;
  const double cpu1 = read_proc().value().cpu_s;
  EXPECT_GE(cpu1 - cpu0, burned - 0.05) << "burned " << burned << " s";
  EXPECT_LE(cpu1 - cpu0, burned + 0.05) << "burned " << burned << " s";
}

}  // namespace
}  // namespace terraloc::service
