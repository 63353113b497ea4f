#include "coordinator/service/zap_authenticator.hpp"

#include <iterator>

#include <zmq_addon.hpp>

namespace galimo {
namespace {

std::string Text(const zmq::message_t& m) { return std::string(m.data<char>(), m.size()); }

std::string Z85(const zmq::message_t& binary_key) {
  if (binary_key.size() != 32) return "<" + std::to_string(binary_key.size()) + "-byte key>";
  char text[41] = {};
  zmq_z85_encode(text, binary_key.data<std::uint8_t>(), 32);
  return text;
}

}  // namespace

ZapAuthenticator::ZapAuthenticator(zmq::context_t& context)
    : socket_(context, zmq::socket_type::rep) {
  socket_.set(zmq::sockopt::linger, 0);
  socket_.bind("inproc://zeromq.zap.01");
}

void ZapAuthenticator::Admit(const std::string& domain,
                             const std::map<std::string, wire::CurveKey>& keys,
                             const std::string& role) {
  for (const auto& [z85, key] : keys) users_[domain][z85] = role + ":" + key.name;
}

// Request frames (RFC 27): version, request id, domain, address, identity, mechanism, credentials.
ZapAuthenticator::Decision ZapAuthenticator::Decide(const std::vector<zmq::message_t>& request) const {
  Decision decision;
  if (request.size() < 6 || Text(request[0]) != "1.0") return decision;
  decision.domain = Text(request[2]);
  decision.address = Text(request[3]);
  if (Text(request[5]) != "CURVE" || request.size() != 7) return decision;
  decision.key_z85 = Z85(request[6]);
  const auto domain = users_.find(decision.domain);
  if (domain == users_.end()) return decision;
  const auto user = domain->second.find(decision.key_z85);
  if (user == domain->second.end()) return decision;
  decision.admitted = true;
  decision.user_id = user->second;
  return decision;
}

std::vector<ZapAuthenticator::Decision> ZapAuthenticator::Answer(int budget) {
  std::vector<Decision> decisions;
  for (int i = 0; i < budget; ++i) {
    std::vector<zmq::message_t> request;
    if (!zmq::recv_multipart(socket_, std::back_inserter(request), zmq::recv_flags::dontwait)) break;
    const Decision decision = Decide(request);
    const std::string request_id = request.size() > 1 ? Text(request[1]) : "";
    std::vector<zmq::message_t> reply;
    reply.emplace_back(std::string("1.0"));
    reply.emplace_back(request_id);
    reply.emplace_back(std::string(decision.admitted ? "200" : "400"));
    reply.emplace_back(std::string(decision.admitted ? "OK" : "key not admitted"));
    reply.emplace_back(decision.user_id);
    reply.emplace_back();  // no metadata
    zmq::send_multipart(socket_, reply);
    decisions.push_back(decision);
  }
  return decisions;
}

std::string RoleOf(const std::string& user_id) {
  const std::size_t colon = user_id.find(':');
  return colon == std::string::npos ? "" : user_id.substr(0, colon);
}

std::string KeyNameOf(const std::string& user_id) {
  const std::size_t colon = user_id.find(':');
  return colon == std::string::npos ? user_id : user_id.substr(colon + 1);
}

}  // namespace galimo
