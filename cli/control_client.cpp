#include "cli/control_client.hpp"

#include <cstdlib>

#include <CLI/CLI.hpp>
#include <zmq.hpp>

#include "proto/endpoint_file.hpp"

namespace galimo::cli {

std::string DefaultControlEndpoint() {
  const char* env = std::getenv("GALIMO_CONTROL");
  return env && *env ? env : "tcp://127.0.0.1:5556";
}

StatusOr<ResolvedControl> Resolve(const ControlTarget& target) {
  ResolvedControl resolved{target.endpoint, std::nullopt};
  std::string server_key;
  if (!target.coordinator_file.empty()) {
    StatusOr<wire::CoordinatorEndpoints> published = wire::ReadEndpointFile(target.coordinator_file);
    if (!published.ok()) return published.status();
    resolved.endpoint = published->control;
    server_key = published->public_key;
  }
  if (!target.coordinator_key.empty()) {
    StatusOr<wire::CurveKey> key = wire::ReadPublicKey(target.coordinator_key);
    if (!key.ok()) return key.status();
    server_key = key->public_z85;
  }
  if (target.secret_key.empty()) {
    if (!server_key.empty()) {
      return Status::Error("the coordinator uses CURVE keys: give --secret-key (or $GALIMO_SECRET_KEY)");
    }
    return resolved;
  }
  if (server_key.empty()) {
    return Status::Error("--secret-key needs the coordinator's public key: --coordinator-key or "
                         "--coordinator-file (or $GALIMO_COORDINATOR_KEY / $GALIMO_COORDINATOR_FILE)");
  }
  StatusOr<wire::CurveKey> own = wire::ReadSecretKey(target.secret_key);
  if (!own.ok()) return own.status();
  resolved.keys = wire::CurveClientKeys{*own, server_key};
  return resolved;
}

void AddControlTargetOptions(CLI::App& cmd, ControlTarget& target) {
  cmd.add_option("--control", target.endpoint,
                 "the coordinator's control endpoint (default $GALIMO_CONTROL or "
                 "tcp://127.0.0.1:5556)")
      ->capture_default_str();
  cmd.add_option("--coordinator-file", target.coordinator_file,
                 "the coordinator's endpoint file (--endpoint-file): its control endpoint and key")
      ->envname("GALIMO_COORDINATOR_FILE");
  cmd.add_option("--secret-key", target.secret_key,
                 "this client's CURVE key (NAME.key from galimo keygen), when the coordinator uses keys")
      ->envname("GALIMO_SECRET_KEY");
  cmd.add_option("--coordinator-key", target.coordinator_key,
                 "the coordinator's public key (its NAME.pub)")
      ->envname("GALIMO_COORDINATOR_KEY");
}

StatusOr<wire::ControlReply> CallCoordinator(const ResolvedControl& target,
                                             const wire::ControlRequest& request, int timeout_ms,
                                             zmq::context_t* shared_context) {
  const std::string& endpoint = target.endpoint;
  try {
    zmq::context_t own_context(shared_context ? 0 : 1);
    zmq::socket_t socket(shared_context ? *shared_context : own_context, zmq::socket_type::req);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(64 * wire::kMaxMessageBytes));
    if (target.keys) wire::MakeCurveClient(socket, *target.keys);
    socket.connect(endpoint);
    wire::Envelope envelope;
    *envelope.mutable_control_request() = request;
    const std::string payload = wire::Encode(envelope);
    socket.send(zmq::buffer(payload), zmq::send_flags::none);
    zmq::pollitem_t items[] = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(timeout_ms));
    zmq::message_t reply;
    if (!(items[0].revents & ZMQ_POLLIN) || !socket.recv(reply, zmq::recv_flags::dontwait)) {
      return Status::Error("no coordinator answered at " + endpoint + " within " +
                           std::to_string(timeout_ms / 1000.0).substr(0, 3) +
                           " s (is `galimo coordinator` running? --control / $GALIMO_CONTROL" +
                           (target.keys ? "; are this client's key admitted and the "
                                          "coordinator's key right?"
                                        : "") +
                           ")");
    }
    wire::Envelope answer;
    if (!answer.ParseFromArray(reply.data(), static_cast<int>(reply.size())) ||
        answer.body_case() != wire::Envelope::kControlReply) {
      return Status::Error("the coordinator at " + endpoint + " sent an undecodable reply");
    }
    return answer.control_reply();
  } catch (const zmq::error_t& e) {
    return Status::Error("control endpoint " + endpoint + ": " + e.what());
  }
}

StatusOr<wire::ControlReply> CallCoordinator(const std::string& endpoint,
                                             const wire::ControlRequest& request, int timeout_ms,
                                             zmq::context_t* context) {
  return CallCoordinator(ResolvedControl{endpoint, std::nullopt}, request, timeout_ms, context);
}

}  // namespace galimo::cli
