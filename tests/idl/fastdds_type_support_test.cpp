// SafeTypeSupport: a payload fastcdr cannot decode is refused, not thrown.
#include "wire/fastdds_type_support.hpp"

#include <gtest/gtest.h>


#include "terraloc_fastdds/terralocPubSubTypes.h"

namespace terraloc::wire::fastdds {
namespace {

using eprosima::fastrtps::rtps::SerializedPayload_t;

// SerializedPayload_t owns a raw buffer and has only the implicit (shallow)
// copy: never return or copy one; fill one in place.
/// Encodes an AttitudeSample into `p` with the byte of its has_roll boolean set to `b`.
void encode_with_has_roll_byte(unsigned char b, SerializedPayload_t* p) {
  ::terraloc::AttitudeSamplePubSubType type;
  ::terraloc::AttitudeSample s;
  s.vehicle_id("vehicle-0");
  p->reserve(type.m_typeSize);
  ASSERT_TRUE(type.serialize(&s, p));
  // 4-byte encapsulation + string (4 + 10) padded to 16, then five 8-byte fields.
  const std::size_t has_roll = 4 + 16 + 5 * 8;
  ASSERT_LT(has_roll, p->length);
  p->data[has_roll] = b;
}

// Seen while writing tests/fuzz/fuzz_cdr_fastdds: the generated deserialize() catches
// only NotEnoughMemoryException; fastcdr throws BadParamException for a
// boolean byte other than 0/1, which escaped a Fast DDS reader's take().
TEST(FastDdsTypeSupport, BadBooleanByteIsRefusedNotThrown) {
  SerializedPayload_t p;
  encode_with_has_roll_byte(2, &p);
  ::terraloc::AttitudeSample out;
  ::terraloc::AttitudeSamplePubSubType generated;
  EXPECT_ANY_THROW(generated.deserialize(&p, &out));  // the library behaviour this test protects against
  SafeTypeSupport<::terraloc::AttitudeSamplePubSubType> safe;
  bool ok = true;
  EXPECT_NO_THROW(ok = safe.deserialize(&p, &out));
  EXPECT_FALSE(ok);
}

TEST(FastDdsTypeSupport, ValidPayloadStillDecodes) {
  SerializedPayload_t p;
  encode_with_has_roll_byte(1, &p);
  ::terraloc::AttitudeSample out;
  SafeTypeSupport<::terraloc::AttitudeSamplePubSubType> safe;
  ASSERT_TRUE(safe.deserialize(&p, &out));
  EXPECT_TRUE(out.has_roll());
  EXPECT_EQ(out.vehicle_id().to_string(), "vehicle-0");
}

TEST(FastDdsTypeSupport, UnknownEncapsulationIsRefused) {
  SerializedPayload_t p;
  encode_with_has_roll_byte(0, &p);
  p.data[0] = 0x01;  // the first byte of the encapsulation header must be 0
  ::terraloc::AttitudeSample out;
  SafeTypeSupport<::terraloc::AttitudeSamplePubSubType> safe;
  bool ok = true;
  EXPECT_NO_THROW(ok = safe.deserialize(&p, &out));
  EXPECT_FALSE(ok);
}

}  // namespace
}  // namespace terraloc::wire::fastdds
