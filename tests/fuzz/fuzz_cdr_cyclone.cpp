// Fuzz target: the CDR decoding of every terraloc topic type by Cyclone DDS
// with the idlc-generated descriptors — the checking pass a Cyclone reader
// runs on each received payload (dds_stream_normalize_data, XCDR1), then the
// read into the C struct and the adapter's conversion to the service message.
// Input: byte 0 picks the type (bits 0-2) and the byte order (bit 3); the
// rest is the CDR body. A decoded sample must re-encode stably.
// libddsc itself is not instrumented: ASan sees only what terraloc code and
// the generated descriptors touch.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "wire/cyclone_convert.hpp"

namespace {

constexpr std::uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1: what both vendors put on the wire

std::vector<unsigned char> encode(const void* sample, const dds_topic_descriptor_t& desc) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, kXcdr1);
  (void)dds_stream_write(&os, static_cast<const char*>(sample), desc.m_ops);
  std::vector<unsigned char> out(os.m_buffer, os.m_buffer + os.m_index);
  dds_ostream_fini(&os);
  return out;
}

template <typename T>
void decode(const dds_topic_descriptor_t& desc, bool bswap, const std::uint8_t* data, std::size_t size) {
  if (size == 0) return;  // a reader never decodes an empty body (it has no encapsulation header)
  std::vector<char> buf(data, data + size);  // normalized in place
  std::uint32_t off = 0;
  if (dds_stream_normalize_data(buf.data(), &off, static_cast<std::uint32_t>(buf.size()), bswap, kXcdr1,
                                desc.m_ops) == nullptr)
    return;  // refused: what a reader drops
  T sample;
  std::memset(&sample, 0, sizeof sample);
  dds_istream_t is;
  dds_istream_init(&is, off, buf.data(), kXcdr1);
  (void)dds_stream_read(&is, reinterpret_cast<char*>(&sample), desc.m_ops);
  dds_istream_fini(&is);
  (void)terraloc::wire::cyclone::from_idl(sample);

  const std::vector<unsigned char> first = encode(&sample, desc);
  dds_stream_free_sample(&sample, desc.m_ops);
  std::vector<char> copy(first.begin(), first.end());
  std::uint32_t off2 = 0;
  if (dds_stream_normalize_data(copy.data(), &off2, static_cast<std::uint32_t>(copy.size()), false, kXcdr1,
                                desc.m_ops) == nullptr)
    std::abort();  // our own encoding must be accepted
  T again;
  std::memset(&again, 0, sizeof again);
  dds_istream_init(&is, off2, copy.data(), kXcdr1);
  (void)dds_stream_read(&is, reinterpret_cast<char*>(&again), desc.m_ops);
  dds_istream_fini(&is);
  const std::vector<unsigned char> second = encode(&again, desc);
  dds_stream_free_sample(&again, desc.m_ops);
  if (first != second) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool bswap = (data[0] & 8) != 0;
  const std::uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  switch ((data[0] & 7) % 6) {
    case 0: decode<terraloc_AttitudeSample>(terraloc_AttitudeSample_desc, bswap, body, n); break;
    case 1: decode<terraloc_SessionControl>(terraloc_SessionControl_desc, bswap, body, n); break;
    case 2: decode<terraloc_SessionCommand>(terraloc_SessionCommand_desc, bswap, body, n); break;
    case 3: decode<terraloc_PositionEstimate>(terraloc_PositionEstimate_desc, bswap, body, n); break;
    case 4: decode<terraloc_SessionStatus>(terraloc_SessionStatus_desc, bswap, body, n); break;
    default: decode<terraloc_CommandAck>(terraloc_CommandAck_desc, bswap, body, n); break;
  }
  return 0;
}
