// Conversion between the fastddsgen-generated C++ types and the service
// messages. Bounds are checked by the caller (fits_bounds) before to_idl().
#pragma once

#include <vector>

#include "wire/batching.hpp"
#include "wire/messages.hpp"
#include "terraloc_fastdds/terraloc.h"

namespace terraloc::wire::fastdds {

void to_idl(const SampleMsg& m, ::terraloc::AttitudeSample& out);
void to_idl(const EstimateMsg& m, ::terraloc::PositionEstimate& out);
void to_idl(const ControlMsg& m, ::terraloc::SessionControl& out);

void to_idl(const SessionStatusMsg& m, ::terraloc::SessionStatus& out);
void to_idl(const CommandMsg& m, ::terraloc::SessionCommand& out);
void to_idl(const CommandAck& m, ::terraloc::CommandAck& out);

SampleMsg from_idl(const ::terraloc::AttitudeSample& s);
SessionStatusMsg from_idl(const ::terraloc::SessionStatus& s);
CommandMsg from_idl(const ::terraloc::SessionCommand& s);
CommandAck from_idl(const ::terraloc::CommandAck& s);
EstimateMsg from_idl(const ::terraloc::PositionEstimate& s);
ControlMsg from_idl(const ::terraloc::SessionControl& s);
void to_idl(const HandOverMsg& m, ::terraloc::SessionHandOver& out);
void to_idl(const ShardHeartbeatMsg& m, ::terraloc::ShardHeartbeat& out);
HandOverMsg from_idl(const ::terraloc::SessionHandOver& s);
ShardHeartbeatMsg from_idl(const ::terraloc::ShardHeartbeat& s);

void to_idl(const HeartbeatMsg& m, ::terraloc::ServerHeartbeat& out);
HeartbeatMsg from_idl(const ::terraloc::ServerHeartbeat& s);

/// Fleet batches: the header, and the items appended to `out` as messages.
BatchHeader header(const ::terraloc::AttitudeBatch& b);
BatchHeader header(const ::terraloc::EstimateBatch& b);
void append(const ::terraloc::AttitudeBatch& b, std::vector<SampleMsg>& out);
void append(const ::terraloc::EstimateBatch& b, std::vector<EstimateMsg>& out);

}  // namespace terraloc::wire::fastdds
