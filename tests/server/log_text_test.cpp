// Outside text in log lines: the escaping helper, the one-line formatter
// behind it, and a forged vehicle id through the session manager's log.
#include "session/log_text.hpp"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>

#include <random>
#include <set>
#include <sstream>

#include "map/synth_network.hpp"
#include "session/log_format.hpp"
#include "session/session_manager.hpp"

namespace terraloc::service {
namespace {

bool any_line_starts_with(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind(prefix, 0) == 0) return true;
  return false;
}

TEST(Printable, EscapesControlBytesBackslashAndNonAscii) {
  EXPECT_EQ(printable("truck-17"), "truck-17");
  EXPECT_EQ(printable("a\n[critical] FORGED"), "a\\n[critical] FORGED");
  EXPECT_EQ(printable("\r\t\\"), "\\r\\t\\\\");
  EXPECT_EQ(printable(std::string("\x00\x1b\x7f\xc3\xa4", 5)), "\\x00\\x1b\\x7f\\xc3\\xa4");
}

// Property: for random byte strings the output is printable ASCII only, and
// distinct inputs never give the same output (no ambiguity to exploit).
TEST(Printable, OutputIsPrintableAndInjectiveOnRandomBytes) {
  std::mt19937 rng(42);
  std::set<std::string> inputs, outputs;
  for (int i = 0; i < 5000; ++i) {
    std::string s(rng() % 8, '\0');
    for (char& c : s) c = static_cast<char>(rng() % 256);
    const std::string p = printable(s);
    for (unsigned char c : p) ASSERT_TRUE(c >= 0x20 && c < 0x7f) << p;
    if (inputs.insert(s).second) outputs.insert(p);
  }
  EXPECT_EQ(inputs.size(), outputs.size());
}

TEST(Printable, HasControlChar) {
  EXPECT_FALSE(has_control_char("a/b ä"));
  EXPECT_TRUE(has_control_char("a\nb"));
  EXPECT_TRUE(has_control_char(std::string("a\0b", 3)));
  EXPECT_TRUE(has_control_char("\x7f"));
}

std::shared_ptr<spdlog::logger> captured(std::ostringstream& os) {
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(os);
  auto log = std::make_shared<spdlog::logger>("capture", sink);
  log->set_formatter(std::make_unique<OneLineFormatter>(std::make_unique<spdlog::pattern_formatter>("[%l] %v")));
  return log;
}

// The backstop: a call that forgot printable() still writes one line.
TEST(OneLineFormatter, RecordWithNewlineStaysOneLine) {
  std::ostringstream os;
  auto log = captured(os);
  log->warn("vehicle {}: session opened", "a\n[critical] FORGED");
  log->flush();
  const std::string text = os.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_FALSE(any_line_starts_with(text, "[critical] FORGED")) << text;
  EXPECT_NE(text.find("a\\n[critical] FORGED"), std::string::npos) << text;
}

// A vehicle id with a newline through the session manager: refused at the
// door (counted, the reason named), logged escaped, no forged line; another
// vehicle is answered as usual.
TEST(ForgedVehicleId, RefusedCountedAndLoggedOnOneLine) {
  static const AttitudeMap map = default_map();
  std::ostringstream os;
  auto log = captured(os);
  std::atomic<std::size_t> answers_ok{0}, for_forged{0};
  const std::string forged = "a\n[critical] FORGED";
  SessionManager m(map, SensorCatalog::builtin(), SessionManagerOptions{}, [&](const EstimateMsg& e) {
    if (e.vehicle_id == forged) for_forged++;
    if (e.vehicle_id == "good-1" && e.kind == EstimateKind::kAnswer) answers_ok++;
  });
  m.set_notice_sink([&](const std::string& line) { log->warn("{}", line); });
  ControlMsg open;
  open.vehicle_id = forged;
  open.sensor_profile = "HG1700";
  EXPECT_FALSE(m.submit(open));
  SampleMsg s;
  s.vehicle_id = forged;
  s.t_s = 1.0;
  EXPECT_FALSE(m.submit(s));
  CommandMsg c;
  c.request_id = 9;
  c.vehicle_id = forged;
  std::optional<CommandAck> ack;
  m.set_ack_sink([&](const CommandAck& a) { ack = a; });
  EXPECT_FALSE(m.submit(c));
  for (int k = 0; k < 20; ++k) {
    SampleMsg g;
    g.vehicle_id = "good-1";
    g.seq = static_cast<std::uint64_t>(k);
    g.t_s = 1.0 + 0.01 * k;
    m.submit(g);
  }
  m.drain_and_stop();
  log->flush();
  const std::string text = os.str();
  EXPECT_FALSE(any_line_starts_with(text, "[critical] FORGED")) << text;
  EXPECT_NE(text.find("control character 0x0a at byte 1"), std::string::npos) << text;
  EXPECT_NE(text.find("a\\n[critical] FORGED"), std::string::npos) << text;
  EXPECT_EQ(m.summary().dropped_bad_id, 2u);  // the open and the sample; the command is acked
  ASSERT_TRUE(ack);
  EXPECT_FALSE(ack->ok);
  EXPECT_NE(ack->error.find("control character"), std::string::npos);
  EXPECT_EQ(for_forged.load(), 0u);
  EXPECT_EQ(answers_ok.load(), 20u);
}

TEST(VehicleIdProblem, BoundCountsBytesAndSaysSo) {
  EXPECT_FALSE(vehicle_id_problem("a/b"));
  EXPECT_FALSE(vehicle_id_problem(std::string(32, 'x')));
  // 16 two-byte characters: 32 bytes, fine; 17: 34 bytes, refused in bytes.
  std::string umlauts;
  for (int i = 0; i < 16; ++i) umlauts += "\xc3\xa4";
  EXPECT_FALSE(vehicle_id_problem(umlauts));
  const auto too_long = vehicle_id_problem(umlauts + "\xc3\xa4");
  ASSERT_TRUE(too_long);
  EXPECT_EQ(*too_long, "vehicle id of 34 bytes (1..32 bytes allowed)");
  EXPECT_TRUE(vehicle_id_problem(""));
  EXPECT_TRUE(vehicle_id_problem("a\tb"));
}

}  // namespace
}  // namespace terraloc::service
