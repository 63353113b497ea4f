#pragma once
// CURVE key pairs and the authorised keys of a coordinator (glue: files in, keys out).
//
// `galimo keygen --name NAME --out DIR` writes DIR/NAME.key (mode 0600: the secret key and its
// public key) and DIR/NAME.pub (the public key to hand to the other side). Both are text:
//   # galimo CURVE key "NAME" (Z85, ZeroMQ RFC 32)
//   name=NAME
//   public=<40 Z85 characters>
//   secret=<40 Z85 characters>          (only in NAME.key)
// A coordinator admits the public keys in a directory of *.pub files (or one file); the key's name
// is the peer's identity in logs, `galimo workers` and the control roles. A secret key file that
// group or others may read is refused (like ssh does).

#include <filesystem>
#include <map>
#include <string>

#include "common/status.hpp"

namespace zmq {
class socket_t;
}

namespace galimo::wire {

struct CurveKey {
  std::string name;        // from the file ("worker-node17")
  std::string public_z85;  // 40 characters
  std::string secret_z85;  // 40 characters; empty for a public key
};

// Whether this libzmq can do CURVE (it is built with libsodium).
bool CurveAvailable();

// A new key pair (zmq_curve_keypair). Error when CURVE is not available.
StatusOr<CurveKey> GenerateCurveKey(const std::string& name);

// Writes DIR/NAME.key (0600) and DIR/NAME.pub (0644); refuses to overwrite either.
Status WriteCurveKey(const std::filesystem::path& dir, const CurveKey& key);

// A NAME.key file (public and secret key). Errors name the file: missing, readable by group or
// others, malformed, or a public key that does not belong to the secret key.
StatusOr<CurveKey> ReadSecretKey(const std::filesystem::path& file);

// A NAME.pub file, or a NAME.key file (its secret part is ignored).
StatusOr<CurveKey> ReadPublicKey(const std::filesystem::path& file);

// The keys a coordinator admits: every *.pub in a directory, or one file. Keyed by public key
// (Z85); an empty directory admits nobody. Errors name the file at fault; two files with the same
// key or the same name are an error.
StatusOr<std::map<std::string, CurveKey>> ReadAuthorisedKeys(const std::filesystem::path& path);

// The keys a client (worker or CLI) speaks to a coordinator with: its own pair and the
// coordinator's public key.
struct CurveClientKeys {
  CurveKey own;
  std::string server_public_z85;
};

// Before bind: `socket` becomes a CURVE server with the coordinator's key; every handshake is then
// decided by the ZAP handler of the socket's context for `zap_domain`.
void MakeCurveServer(zmq::socket_t& socket, const CurveKey& own, const std::string& zap_domain);
// Before connect: `socket` becomes a CURVE client of the coordinator.
void MakeCurveClient(zmq::socket_t& socket, const CurveClientKeys& keys);

}  // namespace galimo::wire
