// Conversion between the idlc-generated C types and the service messages.
// Bounds are checked by the caller (fits_bounds) before to_idl().
#pragma once

#include <vector>

#include "wire/batching.hpp"
#include "wire/messages.hpp"
#include "terraloc.h"

namespace terraloc::wire::cyclone {

void to_idl(const SampleMsg& m, terraloc_AttitudeSample& out);
void to_idl(const EstimateMsg& m, terraloc_PositionEstimate& out);
/// `out.route_hint` borrows m.route's buffer: keep `m` alive while writing.
void to_idl(const ControlMsg& m, terraloc_SessionControl& out);

void to_idl(const SessionStatusMsg& m, terraloc_SessionStatus& out);
void to_idl(const CommandMsg& m, terraloc_SessionCommand& out);
void to_idl(const CommandAck& m, terraloc_CommandAck& out);

SampleMsg from_idl(const terraloc_AttitudeSample& s);
SessionStatusMsg from_idl(const terraloc_SessionStatus& s);
CommandMsg from_idl(const terraloc_SessionCommand& s);
CommandAck from_idl(const terraloc_CommandAck& s);
EstimateMsg from_idl(const terraloc_PositionEstimate& s);
ControlMsg from_idl(const terraloc_SessionControl& s);
/// `out.state` / `out.owned` borrow the message's buffers: keep `m` alive while writing.
void to_idl(const HandOverMsg& m, terraloc_SessionHandOver& out);
void to_idl(const ShardHeartbeatMsg& m, terraloc_ShardHeartbeat& out);
HandOverMsg from_idl(const terraloc_SessionHandOver& s);
ShardHeartbeatMsg from_idl(const terraloc_ShardHeartbeat& s);

void to_idl(const HeartbeatMsg& m, terraloc_ServerHeartbeat& out);
HeartbeatMsg from_idl(const terraloc_ServerHeartbeat& s);

/// Fleet batches: the header, and the items appended to `out` as messages.
BatchHeader header(const terraloc_AttitudeBatch& b);
BatchHeader header(const terraloc_EstimateBatch& b);
void append(const terraloc_AttitudeBatch& b, std::vector<SampleMsg>& out);
void append(const terraloc_EstimateBatch& b, std::vector<EstimateMsg>& out);

}  // namespace terraloc::wire::cyclone
