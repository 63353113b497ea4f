#pragma once
// One request to the coordinator's control endpoint (a REQ socket with a timeout: a coordinator
// that does not answer gives an error, never a hang), and the flags every control client shares.

#include <optional>
#include <string>

#include "common/status.hpp"
#include "proto/curve_keys.hpp"
#include "proto/wire.hpp"

namespace CLI {
class App;
}
namespace zmq {
class context_t;
}

namespace galimo::cli {

inline constexpr int kControlTimeoutMs = 5000;

// $GALIMO_CONTROL if set, else tcp://127.0.0.1:5556.
std::string DefaultControlEndpoint();

// Where and how a client reaches the control socket: an endpoint, or the coordinator's endpoint
// file (its control= and public_key=), and with CURVE the client's key pair and the
// coordinator's public key. Each flag has a GALIMO_* variable, so a cluster script sets them once.
struct ControlTarget {
  std::string endpoint = DefaultControlEndpoint();  // --control, $GALIMO_CONTROL
  std::string coordinator_file;                     // --coordinator-file, $GALIMO_COORDINATOR_FILE
  std::string secret_key;                           // --secret-key, $GALIMO_SECRET_KEY
  std::string coordinator_key;                      // --coordinator-key, $GALIMO_COORDINATOR_KEY
};

struct ResolvedControl {
  std::string endpoint;
  std::optional<wire::CurveClientKeys> keys;
};

// Reads the files the target names; messages name the file at fault.
StatusOr<ResolvedControl> Resolve(const ControlTarget& target);

// --control, --coordinator-file, --secret-key and --coordinator-key on `cmd`.
void AddControlTargetOptions(CLI::App& cmd, ControlTarget& target);

StatusOr<wire::ControlReply> CallCoordinator(const ResolvedControl& target,
                                             const wire::ControlRequest& request,
                                             int timeout_ms = kControlTimeoutMs,
                                             zmq::context_t* context = nullptr);
// Without keys.
StatusOr<wire::ControlReply> CallCoordinator(const std::string& endpoint,
                                             const wire::ControlRequest& request,
                                             int timeout_ms = kControlTimeoutMs,
                                             zmq::context_t* context = nullptr);

}  // namespace galimo::cli
