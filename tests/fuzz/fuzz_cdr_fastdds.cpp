// Fuzz target: the CDR decoding of every terraloc topic type by the
// fastddsgen-generated type support (what a Fast DDS reader runs on each
// received payload), then the adapter's conversion to the service message.
// Input: byte 0 picks the type; the rest is the payload (encapsulation + body).
// A decoded sample must re-encode to bytes that decode and re-encode the same.
#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "wire/fastdds_convert.hpp"
#include "wire/fastdds_type_support.hpp"
#include "terraloc_fastdds/terralocPubSubTypes.h"

namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

template <typename PubSubType>
void decode(const std::uint8_t* data, std::size_t size) {
  terraloc::wire::fastdds::SafeTypeSupport<PubSubType> type;
  SerializedPayload_t in(static_cast<std::uint32_t>(size));
  if (size > 0) std::memcpy(in.data, data, size);
  in.length = static_cast<std::uint32_t>(size);
  typename PubSubType::type sample;
  if (!type.deserialize(&in, &sample)) return;
  (void)terraloc::wire::fastdds::from_idl(sample);

  // Re-encode (fails only for sequences longer than their IDL bound, which
  // the decoder does not enforce), decode, re-encode: the bytes must agree.
  SerializedPayload_t first(type.m_typeSize);
  if (!type.serialize(&sample, &first)) return;
  typename PubSubType::type again;
  if (!type.deserialize(&first, &again)) std::abort();
  SerializedPayload_t second(type.m_typeSize);
  if (!type.serialize(&again, &second)) std::abort();
  if (first.length != second.length || std::memcmp(first.data, second.data, first.length) != 0) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  switch (data[0] % 6) {
    case 0: decode<terraloc::AttitudeSamplePubSubType>(body, n); break;
    case 1: decode<terraloc::SessionControlPubSubType>(body, n); break;
    case 2: decode<terraloc::SessionCommandPubSubType>(body, n); break;
    case 3: decode<terraloc::PositionEstimatePubSubType>(body, n); break;
    case 4: decode<terraloc::SessionStatusPubSubType>(body, n); break;
    default: decode<terraloc::CommandAckPubSubType>(body, n); break;
  }
  return 0;
}
