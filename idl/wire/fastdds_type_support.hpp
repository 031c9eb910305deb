// Fast DDS type support that refuses malformed payloads instead of throwing.
// The fastddsgen 2.x PubSubType::deserialize catches only fastcdr's
// NotEnoughMemoryException; any other fastcdr exception (BadParamException
// for a bool byte other than 0/1, or an unknown encapsulation) escapes from
// it (tests/idl/fastdds_type_support_test.cpp). Rather than rely on the
// Fast DDS reader catching it, the payload is refused here.
#pragma once

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/rtps/common/SerializedPayload.h>

namespace terraloc::wire::fastdds {

template <typename PubSubType>
class SafeTypeSupport : public PubSubType {
 public:
  /// False (the sample is dropped) for any payload fastcdr cannot decode.
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

}  // namespace terraloc::wire::fastdds
