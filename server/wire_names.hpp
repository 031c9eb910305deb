// The wire layer's names (idl/wire: messages, options, endpoints) in the
// service's namespace, so server code says SampleMsg or ServerEndpoint
// unqualified. The messages themselves live in the wire layer.
#pragma once

#include "wire/messages.hpp"

namespace terraloc::service {
using namespace ::terraloc::wire;  // NOLINT(google-build-using-namespace): one bridge for the whole server
}  // namespace terraloc::service
