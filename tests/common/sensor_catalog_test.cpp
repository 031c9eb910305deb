// Tests of the sensor catalog: the seed's Table 3 values and parse errors.
#include "sensor/sensor_catalog.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace terraloc {
namespace {

TEST(SensorCatalog, BuiltinHoldsSeedTable3) {
  const auto& cat = SensorCatalog::builtin();
  struct Row { const char* name; double N, B; };
  for (const Row& r : {Row{"HG1700", 0.0016, 0.0003}, Row{"Landmark 30", 0.01, 0.003},
                       Row{"landmark10", 0.014, 0.007}, Row{"ADIS16367", 0.033, 0.013},
                       Row{"tactical", 0.001, 0.0001}, Row{"MEMS", 0.01, 0.01}}) {
    const SensorProfile* p = cat.find(r.name);
    ASSERT_NE(p, nullptr) << r.name;
    EXPECT_DOUBLE_EQ(p->gyro.N_deg_per_sqrt_s, r.N) << r.name;
    EXPECT_DOUBLE_EQ(p->gyro.B_deg_per_s, r.B) << r.name;
  }
  EXPECT_EQ(cat.find("nonexistent"), nullptr);
}

TEST(SensorCatalog, AssumedFieldsAreMarked) {
  const SensorProfile* p = SensorCatalog::builtin().find("HG1700");
  ASSERT_NE(p, nullptr);
  EXPECT_NE(std::find(p->assumed.begin(), p->assumed.end(), "price_usd"), p->assumed.end());
}

TEST(SensorCatalog, ParseErrorsNameEntryAndField) {
  auto r = SensorCatalog::parse(R"({"sensors":[{"name":"x","N":0.1}]})", "f.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("sensors[0]"), std::string::npos);
  EXPECT_NE(r.error().find("\"B\""), std::string::npos);
  auto bad = SensorCatalog::parse("{not json", "g.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("g.json"), std::string::npos);
  auto neg = SensorCatalog::parse(R"({"sensors":[{"name":"x","N":-1,"B":0}]})", "h.json");
  ASSERT_FALSE(neg.ok());
}

// Seen while writing tests/fuzz/fuzz_sensor_catalog: a field of the wrong
// JSON type threw nlohmann::json::type_error out of parse() (the CLI terminated).
TEST(SensorCatalog, WronglyTypedOptionalFieldsAreErrorsNotExceptions) {
  for (const char* doc : {R"({"sensors":[{"name":"x","N":0.1,"B":0.01,"assumed":[1]}]})",
                          R"({"sensors":[{"name":"x","N":0.1,"B":0.01,"grade":5}]})",
                          R"({"sensors":[{"name":"x","N":0.1,"B":0.01,"source":{}}]})"}) {
    Result<SensorCatalog> r = Error{"not run"};
    EXPECT_NO_THROW(r = SensorCatalog::parse(doc, "user.json")) << doc;
    ASSERT_FALSE(r.ok()) << doc;
    EXPECT_NE(r.error().find("user.json: sensors[0]"), std::string::npos) << r.error();
  }
  auto ok = SensorCatalog::parse(R"({"sensors":[{"name":"x","N":0.1,"B":0.01,"grade":null}]})", "u");
  ASSERT_TRUE(ok.ok()) << ok.error();
  EXPECT_EQ(ok->profiles()[0].grade, "");
}

// Found by tests/fuzz/fuzz_sensor_catalog: nlohmann throws out_of_range, not
// parse_error, for a number too large for a double; it escaped parse().
TEST(SensorCatalog, NumberOverflowIsAParseError) {
  Result<SensorCatalog> r = Error{"not run"};
  EXPECT_NO_THROW(r = SensorCatalog::parse(R"({"sensors":[{"name":"x","N":3.1e3081,"B":0}]})", "big.json"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("big.json: not valid JSON"), std::string::npos) << r.error();
}

TEST(SensorCatalog, MergeOverridesByName) {
  SensorCatalog cat = SensorCatalog::builtin();
  auto extra = SensorCatalog::parse(
      R"({"sensors":[{"name":"hg-1700","N":0.002,"B":0.0004,"price_usd":18000},
                     {"name":"MyIMU","N":0.02,"B":0.005,"Tc":50}]})", "extra");
  ASSERT_TRUE(extra.ok()) << extra.error();
  const auto before = cat.profiles().size();
  cat.merge(*extra);
  EXPECT_EQ(cat.profiles().size(), before + 1);
  EXPECT_DOUBLE_EQ(cat.find("HG1700")->gyro.N_deg_per_sqrt_s, 0.002);
  EXPECT_DOUBLE_EQ(cat.find("myimu")->gyro.Tc_s, 50.0);
}

TEST(SensorCatalog, LoadFileRefusesWhatIsNotARegularFile) {
  auto z = SensorCatalog::load_file("/dev/zero");
  ASSERT_FALSE(z.ok());
  EXPECT_EQ(z.error().find("/dev/zero: not a regular file (a character device)"), 0u) << z.error();
  auto d = SensorCatalog::load_file("/tmp");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("(a directory)"), std::string::npos) << d.error();
}

TEST(SensorCatalog, LoadFileDropsAByteOrderMark) {
  const std::string p = std::filesystem::temp_directory_path() / ("terraloc_bom_" + std::to_string(::getpid()) + ".json");
  std::ofstream(p) << "\xEF\xBB\xBF{\"sensors\": [{\"name\": \"bom-imu\", \"N\": 0.01, \"B\": 0.002}]}";
  auto c = SensorCatalog::load_file(p);
  std::filesystem::remove(p);
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_NE(c->find("bom-imu"), nullptr);
}

TEST(SensorCatalog, ValuesBeyondPhysicalBoundsAreRefused) {
  auto n = SensorCatalog::parse(R"({"sensors": [{"name": "x", "N": 1e200, "B": 0.001}]})", "t.json");
  ASSERT_FALSE(n.ok());
  EXPECT_NE(n.error().find("N must be finite and in [0, 10]"), std::string::npos) << n.error();
  auto p = SensorCatalog::parse(R"({"sensors": [{"name": "x", "N": 0.01, "B": 0.001, "price_usd": 1e300}]})", "t.json");
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("\"price_usd\" must be a number in (0, 1e9]"), std::string::npos) << p.error();
}

}  // namespace
}  // namespace terraloc
