// Tests of the little-endian ByteWriter/ByteReader and the versioned frame
// (core/byte_codec.hpp): round trips, the byte layout, and refusal of
// truncated, overlong and damaged input with the failing field named.
#include "core/byte_codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace terraloc {
namespace {

TEST(ByteCodec, EveryTypeRoundTripsAndConsumesExactlyItsBytes) {
  ByteWriter w;
  w.u8(0xAB);
  w.u16(0xBEEF);
  w.u32(0xDEADBEEFu);
  w.u64(0x0123456789ABCDEFull);
  w.f64(-1.0 / 3.0);
  w.f64(std::numeric_limits<double>::infinity());
  w.boolean(true);
  w.boolean(false);
  w.str("segment \x01 name");
  w.bytes({0, 1, 255});
  EXPECT_EQ(w.size(), 1u + 2 + 4 + 8 + 8 + 8 + 1 + 1 + (4 + 14) + (4 + 3));

  ByteReader r(w.buffer().data(), w.size());
  EXPECT_EQ(r.u8("a"), 0xAB);
  EXPECT_EQ(r.u16("b"), 0xBEEF);
  EXPECT_EQ(r.u32("c"), 0xDEADBEEFu);
  EXPECT_EQ(r.u64("d"), 0x0123456789ABCDEFull);
  EXPECT_EQ(r.f64("e"), -1.0 / 3.0);  // bit-exact
  EXPECT_EQ(r.f64("f"), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(r.boolean("g"));
  EXPECT_FALSE(r.boolean("h"));
  EXPECT_EQ(r.str("i", 100), std::string("segment \x01 name"));
  EXPECT_EQ(r.bytes("j", 100), (std::vector<std::uint8_t>{0, 1, 255}));
  EXPECT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
}

TEST(ByteCodec, NanPayloadRoundTripsBitExact) {
  const double nan = std::bit_cast<double>(0x7FF800000000BEEFull);
  ByteWriter w;
  w.f64(nan);
  ByteReader r(w.buffer().data(), w.size());
  EXPECT_EQ(std::bit_cast<std::uint64_t>(r.f64("x")), 0x7FF800000000BEEFull);
}

TEST(ByteCodec, ValuesAreWrittenLittleEndian) {
  ByteWriter w;
  w.u16(0x0102);
  w.u32(0x03040506u);
  w.u64(0x0708090A0B0C0D0Eull);
  w.f64(1.0);  // IEEE 754: 0x3FF0000000000000
  w.str("ab");
  const std::vector<std::uint8_t> want = {0x02, 0x01, 0x06, 0x05, 0x04, 0x03, 0x0E, 0x0D, 0x0C, 0x0B, 0x0A,
                                          0x09, 0x08, 0x07, 0,    0,    0,    0,    0,    0,    0xF0, 0x3F,
                                          2,    0,    0,    0,    'a',  'b'};
  EXPECT_EQ(w.buffer(), want);
  // The reader decodes the same layout from bytes it did not write.
  const std::uint8_t be[] = {0x78, 0x56, 0x34, 0x12};
  ByteReader r(be, sizeof be);
  EXPECT_EQ(r.u32("x"), 0x12345678u);
}

TEST(ByteCodec, PatchOverwritesFourBytesInPlace) {
  ByteWriter w;
  w.u8(9);
  w.u32(0);
  w.u8(7);
  w.patch_u32(1, 0xA1B2C3D4u);
  EXPECT_EQ(w.buffer(), (std::vector<std::uint8_t>{9, 0xD4, 0xC3, 0xB2, 0xA1, 7}));
}

TEST(ByteCodec, TruncatedReadFailsNamesTheFieldAndStaysFailed) {
  const std::uint8_t three[] = {1, 2, 3};
  ByteReader r(three, sizeof three);
  EXPECT_EQ(r.u32("segment id"), 0u);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "truncated in segment id");
  // Later reads return zeros and keep the first reason, even ones that would fit.
  EXPECT_EQ(r.u8("later"), 0u);
  EXPECT_EQ(r.remaining(), 0u);
  EXPECT_EQ(r.error(), "truncated in segment id");
}

TEST(ByteCodec, EveryPrefixOfAValidBufferIsRefused) {
  ByteWriter w;
  w.u16(5);
  w.f64(2.5);
  w.str("hello");
  w.bytes({1, 2, 3, 4});
  w.boolean(true);
  const auto& b = w.buffer();
  for (std::size_t n = 0; n < b.size(); ++n) {
    ByteReader r(b.data(), n);
    r.u16("a");
    r.f64("b");
    r.str("c", 64);
    r.bytes("d", 64);
    r.boolean("e");
    EXPECT_FALSE(r.ok()) << "prefix of " << n << " bytes";
    EXPECT_NE(r.error().find("truncated"), std::string::npos) << r.error();
  }
}

TEST(ByteCodec, BooleanOtherThanZeroOrOneIsRefused) {
  const std::uint8_t two[] = {2};
  ByteReader r(two, 1);
  r.boolean("standstill");
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "standstill: boolean byte is 2");
}

TEST(ByteCodec, CountAboveItsLimitIsRefused) {
  ByteWriter w;
  w.u32(65);
  for (int i = 0; i < 100; ++i) w.u8(0);
  ByteReader r(w.buffer().data(), w.size());
  EXPECT_EQ(r.count("hypotheses", 64), 0u);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "hypotheses: count 65 exceeds 64");
}

TEST(ByteCodec, CountLargerThanTheBytesLeftIsRefusedBeforeAllocating) {
  ByteWriter w;
  w.u32(10);  // ten 8-byte elements announced, 79 bytes follow
  for (int i = 0; i < 79; ++i) w.u8(0);
  {
    ByteReader r(w.buffer().data(), w.size());
    EXPECT_EQ(r.count("particles", 1000, 8), 0u);
    EXPECT_EQ(r.error(), "truncated in particles (count 10)");
  }
  w.u8(0);  // 80 bytes: exactly enough
  ByteReader r(w.buffer().data(), w.size());
  EXPECT_EQ(r.count("particles", 1000, 8), 10u);
  EXPECT_TRUE(r.ok()) << r.error();
}

TEST(ByteCodec, OverlongStringAndBytesAreRefused) {
  ByteWriter w;
  w.str("abcdef");
  {
    ByteReader r(w.buffer().data(), w.size());
    EXPECT_EQ(r.str("name", 5), "");
    EXPECT_EQ(r.error(), "name: count 6 exceeds 5");
  }
  {
    ByteReader r(w.buffer().data(), w.size());
    EXPECT_EQ(r.str("name", 6), "abcdef");
    EXPECT_TRUE(r.ok());
  }
  ByteWriter b;
  b.bytes(std::vector<std::uint8_t>(9, 1));
  ByteReader r(b.buffer().data(), b.size());
  EXPECT_TRUE(r.bytes("blob", 8).empty());
  EXPECT_EQ(r.error(), "blob: count 9 exceeds 8");
}

TEST(ByteCodec, LengthPrefixLongerThanThePayloadIsRefused) {
  ByteWriter w;
  w.u32(1000);  // a damaged length with 3 bytes behind it
  w.u8('a');
  w.u8('b');
  w.u8('c');
  ByteReader r(w.buffer().data(), w.size());
  EXPECT_EQ(r.str("name", 1u << 20), "");
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.error().find("truncated in name"), std::string::npos) << r.error();
}

std::vector<std::uint8_t> frame_of(const std::vector<std::uint8_t>& payload, std::uint16_t version) {
  ByteWriter w;
  begin_frame(w, "TEST", version);
  for (std::uint8_t b : payload) w.u8(b);
  end_frame(w);
  return w.buffer();
}

TEST(ByteFrame, RoundTripsWithHeaderLengthAndCrc) {
  const std::vector<std::uint8_t> payload = {10, 20, 30, 40, 50};
  const auto f = frame_of(payload, 3);
  ASSERT_EQ(f.size(), payload.size() + kFrameOverhead);
  EXPECT_EQ(std::string(f.begin(), f.begin() + 4), "TEST");
  EXPECT_EQ(f[4], 3);  // version, little-endian
  EXPECT_EQ(f[8], payload.size());
  ByteReader crc(f.data() + f.size() - 4, 4);
  EXPECT_EQ(crc.u32("crc"), crc32(f.data(), f.size() - 4));

  const auto p = open_frame(f.data(), f.size(), "TEST", 1, 3, "test blob");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->version, 3);
  EXPECT_EQ(std::vector<std::uint8_t>(p->data, p->data + p->size), payload);
}

TEST(ByteFrame, EmptyPayloadRoundTrips) {
  const auto f = frame_of({}, 1);
  const auto p = open_frame(f.data(), f.size(), "TEST", 1, 1, "test blob");
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->size, 0u);
}

TEST(ByteFrame, TruncatedAndPaddedFramesAreRefused) {
  auto f = frame_of({1, 2, 3, 4, 5, 6}, 1);
  for (std::size_t n = 0; n < f.size(); ++n)
    EXPECT_FALSE(open_frame(f.data(), n, "TEST", 1, 1, "test blob").ok()) << n << " bytes";
  EXPECT_EQ(open_frame(f.data(), 15, "TEST", 1, 1, "test blob").error(),
            "test blob: 15 bytes, shorter than the frame");
  f.push_back(0);
  const auto padded = open_frame(f.data(), f.size(), "TEST", 1, 1, "test blob");
  ASSERT_FALSE(padded.ok());
  EXPECT_NE(padded.error().find("truncated or padded"), std::string::npos) << padded.error();
}

TEST(ByteFrame, EveryFlippedBitIsRefused) {
  const auto good = frame_of({1, 2, 3, 4, 5, 6, 7, 8}, 2);
  for (std::size_t i = 0; i < good.size(); ++i)
    for (int bit = 0; bit < 8; ++bit) {
      auto f = good;
      f[i] ^= static_cast<std::uint8_t>(1u << bit);
      EXPECT_FALSE(open_frame(f.data(), f.size(), "TEST", 1, 2, "test blob").ok()) << "byte " << i << " bit " << bit;
    }
}

TEST(ByteFrame, NamedRefusals) {
  const auto f = frame_of({1, 2}, 4);
  EXPECT_EQ(open_frame(f.data(), f.size(), "OTHR", 1, 4, "blob").error(), "blob: wrong magic (not a blob)");
  EXPECT_EQ(open_frame(f.data(), f.size(), "TEST", 1, 3, "blob").error(), "blob: version 4, this build reads 1..3");
  EXPECT_EQ(open_frame(f.data(), f.size(), "TEST", 5, 6, "blob").error(), "blob: version 4, this build reads 5..6");
  auto r = f;
  r[6] = 1;  // reserved
  EXPECT_EQ(open_frame(r.data(), r.size(), "TEST", 1, 4, "blob").error(), "blob: reserved header field is not 0");
  auto c = f;
  c[12] ^= 0xFF;  // payload byte
  EXPECT_EQ(open_frame(c.data(), c.size(), "TEST", 1, 4, "blob").error(), "blob: CRC-32 mismatch (corrupt)");
}

}  // namespace
}  // namespace terraloc
