// Fast DDS implementation of Transport: reader listeners only wake a receive
// thread, which takes loanable-sequence batches and hands them to the handlers.
#pragma once

#include <memory>

#include "dds/transport.hpp"

namespace terraloc::service {

std::unique_ptr<Transport> make_fastdds_transport(const TransportOptions& opts);

}  // namespace terraloc::service
