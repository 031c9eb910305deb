// Little-endian binary writer and a bounds-checked reader for the versioned
// state formats (tracker and session snapshots): the reader never reads past
// its buffer, and its first failure names the field that was being read.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "core/crc32.hpp"

namespace terraloc {

/// Appends fixed-width little-endian values to a byte vector.
class ByteWriter {
 public:
  void u8(std::uint8_t v) { out_.push_back(v); }
  void u16(std::uint16_t v) { put(v, 2); }
  void u32(std::uint32_t v) { put(v, 4); }
  void u64(std::uint64_t v) { put(v, 8); }
  void f64(double v) { u64(std::bit_cast<std::uint64_t>(v)); }
  void boolean(bool v) { u8(v ? 1 : 0); }
  /// Length (u32) then the bytes.
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    out_.insert(out_.end(), s.begin(), s.end());
  }
  void bytes(const std::vector<std::uint8_t>& b) {
    u32(static_cast<std::uint32_t>(b.size()));
    out_.insert(out_.end(), b.begin(), b.end());
  }
  /// Overwrites 4 bytes at `pos` (a length written before its payload was known).
  void patch_u32(std::size_t pos, std::uint32_t v) {
    for (int i = 0; i < 4; ++i)
      out_[pos + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::size_t size() const { return out_.size(); }
  std::vector<std::uint8_t>& buffer() { return out_; }

 private:
  void put(std::uint64_t v, int n) {
    static_assert(std::endian::native == std::endian::little, "the byte layout assumes a little-endian host");
    const std::size_t at = out_.size();
    out_.resize(at + static_cast<std::size_t>(n));
    std::memcpy(out_.data() + at, &v, static_cast<std::size_t>(n));
  }
  std::vector<std::uint8_t> out_;
};

/// Reads what ByteWriter wrote. Every read past the end (or a bad boolean, or
/// a count above its limit) makes the reader fail: later reads return zeros,
/// and error() names the first field that could not be read.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}

  std::uint8_t u8(const char* what) { return static_cast<std::uint8_t>(get(1, what)); }
  std::uint16_t u16(const char* what) { return static_cast<std::uint16_t>(get(2, what)); }
  std::uint32_t u32(const char* what) { return static_cast<std::uint32_t>(get(4, what)); }
  std::uint64_t u64(const char* what) { return get(8, what); }
  double f64(const char* what) { return std::bit_cast<double>(get(8, what)); }
  bool boolean(const char* what) {
    const std::uint8_t b = u8(what);
    if (b > 1) fail(std::string(what) + ": boolean byte is " + std::to_string(b));
    return b == 1;
  }
  /// A u32 element count, refused above `max` or when fewer than
  /// count × `min_bytes` bytes are left (so a damaged count cannot allocate).
  std::size_t count(const char* what, std::size_t max, std::size_t min_bytes = 1) {
    const std::uint32_t c = u32(what);
    if (c > max) {
      fail(std::string(what) + ": count " + std::to_string(c) + " exceeds " + std::to_string(max));
      return 0;
    }
    if (min_bytes > 0 && c > (n_ - pos_) / min_bytes) {
      fail(std::string("truncated in ") + what + " (count " + std::to_string(c) + ")");
      return 0;
    }
    return c;
  }
  std::string str(const char* what, std::size_t max) {
    const std::size_t len = count(what, max);
    if (!ok() || len > n_ - pos_) {
      if (ok()) fail(std::string("truncated in ") + what);
      return {};
    }
    std::string s(reinterpret_cast<const char*>(p_ + pos_), len);
    pos_ += len;
    return s;
  }
  std::vector<std::uint8_t> bytes(const char* what, std::size_t max) {
    const std::size_t len = count(what, max);
    if (!ok() || len > n_ - pos_) {
      if (ok()) fail(std::string("truncated in ") + what);
      return {};
    }
    std::vector<std::uint8_t> b(p_ + pos_, p_ + pos_ + len);
    pos_ += len;
    return b;
  }

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  std::size_t remaining() const { return n_ - pos_; }
  void fail(std::string why) {
    if (error_.empty()) error_ = std::move(why);
    pos_ = n_;
  }

 private:
  std::uint64_t get(std::size_t k, const char* what) {
    if (!ok()) return 0;
    if (k > n_ - pos_) {
      fail(std::string("truncated in ") + what);
      return 0;
    }
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < k; ++i) v |= static_cast<std::uint64_t>(p_[pos_ + i]) << (8 * i);
    pos_ += k;
    return v;
  }

  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
  std::string error_;
};

/// Frame of a versioned blob: magic (4 bytes), u16 version, u16 reserved (0),
/// u32 payload length, the payload, u32 CRC-32 of everything before it.
inline constexpr std::size_t kFrameOverhead = 16;

/// Writes the frame header; write the payload next, then end_frame().
inline void begin_frame(ByteWriter& w, const char (&magic)[5], std::uint16_t version) {
  for (int i = 0; i < 4; ++i) w.u8(static_cast<std::uint8_t>(magic[i]));
  w.u16(version);
  w.u16(0);
  w.u32(0);  // payload length, patched by end_frame
}
inline void end_frame(ByteWriter& w) {
  w.patch_u32(8, static_cast<std::uint32_t>(w.size() - 12));
  w.u32(crc32(w.buffer().data(), w.size()));
}

/// The payload of a frame, after checking magic, version range, length and CRC.
struct FramePayload {
  std::uint16_t version = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};
inline Result<FramePayload> open_frame(const std::uint8_t* data, std::size_t n, const char (&magic)[5],
                                       std::uint16_t min_version, std::uint16_t max_version,
                                       const char* what) {
  const std::string w(what);
  if (n < kFrameOverhead) return Error{w + ": " + std::to_string(n) + " bytes, shorter than the frame"};
  if (std::memcmp(data, magic, 4) != 0) return Error{w + ": wrong magic (not a " + w + ")"};
  ByteReader r(data + 4, 8);
  FramePayload f;
  f.version = r.u16("version");
  const std::uint16_t reserved = r.u16("reserved");
  const std::uint32_t len = r.u32("length");
  if (f.version < min_version || f.version > max_version)
    return Error{w + ": version " + std::to_string(f.version) + ", this build reads " +
                 std::to_string(min_version) + ".." + std::to_string(max_version)};
  if (reserved != 0) return Error{w + ": reserved header field is not 0"};
  if (len != n - kFrameOverhead)
    return Error{w + ": payload length " + std::to_string(len) + " but " +
                 std::to_string(n - kFrameOverhead) + " bytes present (truncated or padded)"};
  ByteReader c(data + n - 4, 4);
  const std::uint32_t stored = c.u32("crc");
  if (crc32(data, n - 4) != stored) return Error{w + ": CRC-32 mismatch (corrupt)"};
  f.data = data + 12;
  f.size = len;
  return f;
}

}  // namespace terraloc
