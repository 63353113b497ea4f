#include "cli/control_client.hpp"

#include <cstdlib>

#include <zmq.hpp>

namespace galimo::cli {

std::string DefaultControlEndpoint() {
  const char* env = std::getenv("GALIMO_CONTROL");
  return env && *env ? env : "tcp://127.0.0.1:5556";
}

StatusOr<wire::ControlReply> CallCoordinator(const std::string& endpoint,
                                             const wire::ControlRequest& request, int timeout_ms,
                                             zmq::context_t* shared_context) {
  try {
    zmq::context_t own_context(shared_context ? 0 : 1);
    zmq::socket_t socket(shared_context ? *shared_context : own_context, zmq::socket_type::req);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(64 * wire::kMaxMessageBytes));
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
                           " s (is `galimo coordinator` running? --control / $GALIMO_CONTROL)");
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

}  // namespace galimo::cli
