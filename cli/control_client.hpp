#pragma once
// One request to the coordinator's control endpoint (a REQ socket with a timeout: a coordinator
// that does not answer gives an error, never a hang).

#include <string>

#include "common/status.hpp"
#include "proto/wire.hpp"

namespace zmq {
class context_t;
}

namespace galimo::cli {

inline constexpr int kControlTimeoutMs = 5000;

// $GALIMO_CONTROL if set, else tcp://127.0.0.1:5556.
std::string DefaultControlEndpoint();

StatusOr<wire::ControlReply> CallCoordinator(const std::string& endpoint,
                                             const wire::ControlRequest& request,
                                             int timeout_ms = kControlTimeoutMs,
                                             zmq::context_t* context = nullptr);

}  // namespace galimo::cli
