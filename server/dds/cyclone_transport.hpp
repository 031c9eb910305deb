// Cyclone DDS (C API) implementation of Transport: a WaitSet thread takes
// loaned batches with dds_take and hands them to the handlers.
#pragma once

#include <memory>

#include "dds/transport.hpp"

namespace terraloc::service {

std::unique_ptr<Transport> make_cyclone_transport(const TransportOptions& opts);

}  // namespace terraloc::service
