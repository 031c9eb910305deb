// The factories by vendor and role, and the matched-wait helper.
#include "wire/endpoints.hpp"

#include <thread>

#include "wire/vendor_endpoints.hpp"

namespace terraloc::wire {

bool Endpoint::wait_matched(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!all_matched()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

std::unique_ptr<ServerEndpoint> make_server_endpoint(TransportOptions opts) {
  opts.role = TransportRole::kServer;
  return opts.vendor == DdsVendor::kCyclone ? make_cyclone_server(opts) : make_fastdds_server(opts);
}

std::unique_ptr<VehicleEndpoint> make_vehicle_endpoint(TransportOptions opts) {
  opts.role = TransportRole::kClient;
  return opts.vendor == DdsVendor::kCyclone ? make_cyclone_vehicle(opts) : make_fastdds_vehicle(opts);
}

std::unique_ptr<OperatorEndpoint> make_operator_endpoint(TransportOptions opts) {
  opts.role = TransportRole::kOperator;
  return opts.vendor == DdsVendor::kCyclone ? make_cyclone_operator(opts) : make_fastdds_operator(opts);
}

}  // namespace terraloc::wire
