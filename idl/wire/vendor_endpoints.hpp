// The vendors' endpoint constructors behind the factories of endpoints.hpp
// (internal to the wire layer).
#pragma once

#include <memory>

#include "wire/endpoints.hpp"

namespace terraloc::wire {

std::unique_ptr<ServerEndpoint> make_cyclone_server(const TransportOptions& o);
std::unique_ptr<VehicleEndpoint> make_cyclone_vehicle(const TransportOptions& o);
std::unique_ptr<OperatorEndpoint> make_cyclone_operator(const TransportOptions& o);
std::unique_ptr<ServerEndpoint> make_fastdds_server(const TransportOptions& o);
std::unique_ptr<VehicleEndpoint> make_fastdds_vehicle(const TransportOptions& o);
std::unique_ptr<OperatorEndpoint> make_fastdds_operator(const TransportOptions& o);

}  // namespace terraloc::wire
