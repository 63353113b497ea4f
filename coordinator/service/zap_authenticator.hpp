#pragma once
// The coordinator's ZAP handler (ZeroMQ RFC 27): it decides every CURVE handshake of the
// coordinator's sockets. Each socket has a domain ("galimo-workers", "galimo-control") and the
// keys admitted there; an admitted peer's messages carry the User-Id "<role>:<key name>"
// (roles: worker, admin, read), which is how the coordinator knows who sent them. It runs in the
// coordinator's event loop: its REP socket is polled with the others, so there is no thread.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "proto/curve_keys.hpp"

namespace galimo {

inline constexpr const char* kWorkersDomain = "galimo-workers";
inline constexpr const char* kControlDomain = "galimo-control";

class ZapAuthenticator {
 public:
  // Binds inproc://zeromq.zap.01 in `context`: do it before binding the authenticated sockets.
  explicit ZapAuthenticator(zmq::context_t& context);

  // Admits `keys` on `domain` with `role` (adding to what the domain admits already).
  void Admit(const std::string& domain, const std::map<std::string, wire::CurveKey>& keys,
             const std::string& role);

  struct Decision {
    bool admitted = false;
    std::string domain;
    std::string address;   // the peer's IP address
    std::string user_id;   // "<role>:<name>" when admitted
    std::string key_z85;   // the key the peer presented (for the log of a refused one)
  };
  // Answers up to `budget` pending requests; returns the decisions, for counting and logging.
  std::vector<Decision> Answer(int budget);

  zmq::socket_t& socket() { return socket_; }

 private:
  Decision Decide(const std::vector<zmq::message_t>& request) const;

  zmq::socket_t socket_;
  std::map<std::string, std::map<std::string, std::string>> users_;  // domain -> key -> user id
};

// The role of a User-Id ("admin:alice" -> "admin"); "" for an unauthenticated connection.
std::string RoleOf(const std::string& user_id);
// The key name of a User-Id ("admin:alice" -> "alice").
std::string KeyNameOf(const std::string& user_id);

}  // namespace galimo
