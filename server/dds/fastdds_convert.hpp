// Conversion between the fastddsgen-generated C++ types and the service
// messages. Bounds are checked by the caller (fits_bounds) before to_idl().
#pragma once

#include "session/messages.hpp"
#include "terraloc_fastdds/terraloc.h"

namespace terraloc::service::fastdds {

void to_idl(const SampleMsg& m, ::terraloc::AttitudeSample& out);
void to_idl(const EstimateMsg& m, ::terraloc::PositionEstimate& out);
void to_idl(const ControlMsg& m, ::terraloc::SessionControl& out);

SampleMsg from_idl(const ::terraloc::AttitudeSample& s);
EstimateMsg from_idl(const ::terraloc::PositionEstimate& s);
ControlMsg from_idl(const ::terraloc::SessionControl& s);

}  // namespace terraloc::service::fastdds
