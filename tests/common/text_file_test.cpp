// The bounded text reader shared by every file reader: regular files only,
// line / field / size limits that name the line, a BOM dropped, short quotes.
#include "io/text_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace terraloc::io {
namespace {

namespace fs = std::filesystem;

/// The lines read before the reader stopped, and its error ("" at the end of the text).
struct ReadLines {
  std::vector<std::string> lines;
  std::string error;
};

ReadLines lines(const std::string& text, TextLimits lim) {
  std::istringstream in(text);
  LineReader lr(in, lim);
  ReadLines out;
  std::string_view l;
  while (lr.next(&l)) out.lines.emplace_back(l);
  out.error = lr.error();
  return out;
}

TEST(TextFile, LinesWithoutCrAndTheBomOfTheFirstLineOnly) {
  const auto [v, err] = lines("\xEF\xBB\xBFt_s,rate\r\n1,2\n\n\xEF\xBB\xBFx\nlast", {});
  EXPECT_EQ(err, "");
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[0], "t_s,rate");
  EXPECT_EQ(v[1], "1,2");
  EXPECT_EQ(v[2], "");
  EXPECT_EQ(v[3], "\xEF\xBB\xBFx");  // only a leading BOM is a BOM
  EXPECT_EQ(v[4], "last");
}

TEST(TextFile, LineBeyondTheLimitIsAnErrorNamingTheLine) {
  TextLimits lim;
  lim.max_line_bytes = 100;
  // Longer than one read chunk, so the limit holds across chunks.
  const ReadLines v = lines("ok\n" + std::string(200000, '7') + "\nnot reached\n", lim);
  EXPECT_EQ(v.lines.size(), 1u);
  EXPECT_EQ(v.error, "line 2: longer than the 100-byte line limit");
  // Exactly at the limit is fine (a CRLF line's '\r' counts).
  const ReadLines w = lines(std::string(100, 'a') + "\n" + std::string(99, 'b') + "\r\n", lim);
  EXPECT_EQ(w.error, "");
  ASSERT_EQ(w.lines.size(), 2u);
  EXPECT_EQ(w.lines[1], std::string(99, 'b'));
}

TEST(TextFile, InputBeyondTheTotalLimitStops) {
  TextLimits lim;
  lim.max_total_bytes = 1000;
  std::string text;
  for (int i = 0; i < 100000; ++i) text += "1,2\n";
  const std::string err = lines(text, lim).error;
  EXPECT_NE(err.find("exceeds the 1000-byte size limit"), std::string::npos) << err;
}

TEST(TextFile, FieldBeyondTheLimitIsQuotedShort) {
  std::istringstream in("a," + std::string(5000, 'x') + "\n");
  LineReader lr(in);
  std::string_view l;
  ASSERT_TRUE(lr.next(&l));
  std::vector<std::string_view> f;
  EXPECT_FALSE(lr.split(l, &f));
  EXPECT_NE(lr.error().find("line 1, field 2:"), std::string::npos) << lr.error();
  EXPECT_NE(lr.error().find("(5000 bytes) is longer than the 4096-byte field limit"), std::string::npos)
      << lr.error();
  EXPECT_LT(lr.error().size(), 200u);
  std::istringstream ok("a,,b");
  LineReader lr2(ok);
  ASSERT_TRUE(lr2.next(&l));
  ASSERT_TRUE(lr2.split(l, &f));
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f[1], "");
}

TEST(TextFile, QuoteValueCutsLongValuesOnACharacterBoundary) {
  EXPECT_EQ(quote_value("abc"), "'abc'");
  EXPECT_EQ(quote_value("a\tb\x01"), "'a?b?'");
  const std::string big(50 * 1024 * 1024, 'z');
  const std::string q = quote_value(big);
  EXPECT_EQ(q, "'" + std::string(80, 'z') + "\xE2\x80\xA6' (52428800 bytes)");
  // "é" is two bytes: a cut after 3 bytes would split the second one.
  EXPECT_EQ(quote_value("\xC3\xA9\xC3\xA9\xC3\xA9", 3), "'\xC3\xA9\xE2\x80\xA6' (6 bytes)");
}

class RegularFile : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("terraloc_text_file_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(RegularFile, DevicesDirectoriesAndFifosAreRefusedByName) {
  auto z = open_regular_file("/dev/zero", kGiB);
  ASSERT_FALSE(z.ok());
  EXPECT_EQ(z.error(), "/dev/zero: not a regular file (a character device); give a file of the format");
  auto d = check_regular_file(dir_.string(), kGiB);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("(a directory)"), std::string::npos) << d.error();
  const std::string fifo = (dir_ / "pipe").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto p = open_regular_file(fifo, kGiB);  // must not block waiting for a writer
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("(a FIFO (named pipe))"), std::string::npos) << p.error();
  auto m = check_regular_file((dir_ / "missing").string(), kGiB);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().find("missing: cannot open"), std::string::npos) << m.error();
}

TEST_F(RegularFile, SparseFileBeyondTheSizeLimitIsRefusedWithoutReading) {
  const std::string big = (dir_ / "sparse.csv").string();
  { std::ofstream(big) << "t_s,rate_dps\n"; }
  fs::resize_file(big, (std::uintmax_t{2} << 30));  // 2 GiB, sparse
  auto r = open_regular_file(big, kGiB);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("file of 2147483648 bytes exceeds the 1073741824-byte size limit"), std::string::npos)
      << r.error();
  auto ok = open_regular_file(big, 4 * kGiB);
  EXPECT_TRUE(ok.ok());
}

}  // namespace
}  // namespace terraloc::io
