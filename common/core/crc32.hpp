// CRC-32 (IEEE 802.3 / zlib polynomial 0xEDB88320, reflected) of a byte range.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace terraloc {

/// CRC-32 as computed by zlib's crc32() and PNG/gzip (check value of
/// "123456789" is 0xCBF43926). Pass a previous result as `crc` to continue.
inline std::uint32_t crc32(const void* data, std::size_t size, std::uint32_t crc = 0) {
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

}  // namespace terraloc
