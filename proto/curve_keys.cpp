#include "proto/curve_keys.hpp"

#include "proto/key_value_file.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <system_error>

#include <zmq.hpp>

namespace galimo::wire {
namespace {

bool IsZ85Key(const std::string& text) {
  static const std::regex kZ85(R"([0-9a-zA-Z.\-:+=^!/*?&<>()\[\]{}@%$#]{40})");
  return std::regex_match(text, kZ85);
}

bool IsKeyName(const std::string& name) {
  static const std::regex kName("[A-Za-z0-9_.@-]{1,64}");
  return std::regex_match(name, kName);
}

// Reads `key=value` lines into a CurveKey; public and name are required.
StatusOr<CurveKey> ParseKeyFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return FileError(file, "cannot read the key file");
  CurveKey key;
  const Status read = ReadKeyValueLines(in, file, "field", [&key](const std::string& field, const std::string& value) {
    if (field == "name") key.name = value;
    else if (field == "public") key.public_z85 = value;
    else if (field == "secret") key.secret_z85 = value;
    else return false;
    return true;
  });
  if (!read.ok()) return read;
  if (!IsKeyName(key.name)) return FileError(file, "name= missing or not [A-Za-z0-9_.@-]{1,64}");
  if (!IsZ85Key(key.public_z85)) return FileError(file, "public= missing or not a 40-character Z85 key");
  if (!key.secret_z85.empty() && !IsZ85Key(key.secret_z85)) {
    return FileError(file, "secret= is not a 40-character Z85 key");
  }
  return key;
}

std::string KeyText(const CurveKey& key, bool with_secret) {
  std::ostringstream text;
  text << "# galimo CURVE key \"" << key.name << "\" (Z85, ZeroMQ RFC 32)"
       << (with_secret ? ": secret, keep it private" : "") << "\nname=" << key.name
       << "\npublic=" << key.public_z85 << '\n';
  if (with_secret) text << "secret=" << key.secret_z85 << '\n';
  return text.str();
}

Status WriteNew(const std::filesystem::path& file, const std::string& text, mode_t mode) {
  if (std::filesystem::exists(file)) return FileError(file, "exists; not overwritten");
  std::ofstream out(file);
  out << text;
  out.close();
  if (!out) return FileError(file, "cannot write");
  if (::chmod(file.c_str(), mode) != 0) return FileError(file, "cannot set its mode");
  return Status::Ok();
}

}  // namespace

bool CurveAvailable() { return zmq_has("curve") != 0; }

StatusOr<CurveKey> GenerateCurveKey(const std::string& name) {
  if (!IsKeyName(name)) return Status::Error("key name '" + name + "' is not [A-Za-z0-9_.@-]{1,64}");
  if (!CurveAvailable()) return Status::Error("this libzmq has no CURVE support (no libsodium)");
  char public_z85[41] = {}, secret_z85[41] = {};
  if (zmq_curve_keypair(public_z85, secret_z85) != 0) {
    return Status::Error(std::string("zmq_curve_keypair: ") + zmq_strerror(zmq_errno()));
  }
  return CurveKey{name, public_z85, secret_z85};
}

Status WriteCurveKey(const std::filesystem::path& dir, const CurveKey& key) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) return FileError(dir, "cannot create: " + error.message());
  if (Status s = WriteNew(dir / (key.name + ".key"), KeyText(key, true), 0600); !s.ok()) return s;
  return WriteNew(dir / (key.name + ".pub"), KeyText(key, false), 0644);
}

StatusOr<CurveKey> ReadSecretKey(const std::filesystem::path& file) {
  struct stat info {};
  if (::stat(file.c_str(), &info) != 0) return FileError(file, "no such secret key file");
  if (info.st_mode & (S_IRWXG | S_IRWXO)) {
    return FileError(file, "secret key readable by group or others: chmod 600 it");
  }
  StatusOr<CurveKey> key = ParseKeyFile(file);
  if (!key.ok()) return key;
  if (key->secret_z85.empty()) return FileError(file, "holds no secret= (a .pub file?)");
  char derived[41] = {};
  if (zmq_curve_public(derived, key->secret_z85.c_str()) != 0 || key->public_z85 != derived) {
    return FileError(file, "public= does not belong to secret=");
  }
  return key;
}

StatusOr<CurveKey> ReadPublicKey(const std::filesystem::path& file) {
  StatusOr<CurveKey> key = ParseKeyFile(file);
  if (!key.ok()) return key;
  key->secret_z85.clear();
  return key;
}

StatusOr<std::map<std::string, CurveKey>> ReadAuthorisedKeys(const std::filesystem::path& path) {
  std::error_code error;
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(path, error)) {
    for (const auto& entry : std::filesystem::directory_iterator(path, error)) {
      if (entry.path().extension() == ".pub") files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
  } else if (std::filesystem::exists(path, error)) {
    files.push_back(path);
  } else {
    return FileError(path, "no such key file or directory");
  }
  std::map<std::string, CurveKey> keys;
  std::set<std::string> names;
  for (const std::filesystem::path& file : files) {
    StatusOr<CurveKey> key = ReadPublicKey(file);
    if (!key.ok()) return key.status();
    if (keys.count(key->public_z85)) return FileError(file, "the same key as another file");
    if (!names.insert(key->name).second) return FileError(file, "the same name as another file");
    keys.emplace(key->public_z85, std::move(*key));
  }
  return keys;  // possibly none: nobody is admitted there
}

void MakeCurveServer(zmq::socket_t& socket, const CurveKey& own, const std::string& zap_domain) {
  socket.set(zmq::sockopt::zap_domain, zap_domain);
  socket.set(zmq::sockopt::curve_server, 1);
  socket.set(zmq::sockopt::curve_secretkey, own.secret_z85);
}

void MakeCurveClient(zmq::socket_t& socket, const CurveClientKeys& keys) {
  socket.set(zmq::sockopt::curve_serverkey, keys.server_public_z85);
  socket.set(zmq::sockopt::curve_publickey, keys.own.public_z85);
  socket.set(zmq::sockopt::curve_secretkey, keys.own.secret_z85);
}

}  // namespace galimo::wire
