// The factories by vendor and role, and the matched-wait helper.
#include "wire/endpoints.hpp"

#include <optional>
#include <thread>
#include <utility>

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

namespace {
/// `make(opts)` with opts.vendor from `vendor`; null for an unknown name.
template <typename Make>
auto by_name(std::string_view vendor, TransportOptions opts, Make make) -> decltype(make(opts)) {
  const std::optional<DdsVendor> v = parse_vendor(vendor);
  if (!v) return nullptr;
  opts.vendor = *v;
  return make(opts);
}
}  // namespace

std::unique_ptr<ServerEndpoint> make_server_endpoint(std::string_view vendor, TransportOptions opts) {
  return by_name(vendor, std::move(opts),
                 [](TransportOptions o) { return make_server_endpoint(std::move(o)); });
}
std::unique_ptr<VehicleEndpoint> make_vehicle_endpoint(std::string_view vendor, TransportOptions opts) {
  return by_name(vendor, std::move(opts),
                 [](TransportOptions o) { return make_vehicle_endpoint(std::move(o)); });
}
std::unique_ptr<OperatorEndpoint> make_operator_endpoint(std::string_view vendor, TransportOptions opts) {
  return by_name(vendor, std::move(opts),
                 [](TransportOptions o) { return make_operator_endpoint(std::move(o)); });
}

}  // namespace terraloc::wire
