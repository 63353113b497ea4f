#include "proto/endpoint_file.hpp"

#include "proto/key_value_file.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

namespace galimo::wire {
Status WriteEndpointFile(const std::filesystem::path& file, const CoordinatorEndpoints& endpoints) {
  std::ostringstream text;
  text << "# galimo coordinator endpoints (rewritten at every start)\n"
       << "worker=" << endpoints.worker << "\ncontrol=" << endpoints.control << '\n';
  if (!endpoints.public_key.empty()) text << "public_key=" << endpoints.public_key << '\n';
  text << "host=" << endpoints.host << "\npid=" << endpoints.pid << '\n';
  std::error_code error;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), error);
  const std::filesystem::path temporary = file.string() + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::trunc);
    out << text.str();
    out.flush();
    if (!out) return FileError(temporary, std::string("cannot write: ") + std::strerror(errno));
  }
  std::filesystem::rename(temporary, file, error);
  if (error) {
    std::filesystem::remove(temporary, error);
    return FileError(file, "cannot replace: " + error.message());
  }
  return Status::Ok();
}

StatusOr<CoordinatorEndpoints> ReadEndpointFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    return FileError(file, std::string("cannot read the coordinator's endpoint file (") +
                               std::strerror(errno) + "): is the coordinator running?");
  }
  CoordinatorEndpoints endpoints;
  const Status read = ReadKeyValueLines(in, file, "key", [&endpoints](const std::string& key, const std::string& value) {
    if (key == "worker") endpoints.worker = value;
    else if (key == "control") endpoints.control = value;
    else if (key == "public_key") endpoints.public_key = value;
    else if (key == "host") endpoints.host = value;
    else if (key == "pid") endpoints.pid = std::atoll(value.c_str());
    else return false;
    return true;
  });
  if (!read.ok()) return read;
  if (endpoints.worker.empty() || endpoints.control.empty()) {
    return FileError(file, "names no worker= or no control= endpoint (half written?)");
  }
  return endpoints;
}

std::string AdvertisedEndpoint(const std::string& bound, const std::string& host) {
  for (const char* wildcard : {"tcp://0.0.0.0:", "tcp://*:"}) {
    const std::string prefix = wildcard;
    if (bound.rfind(prefix, 0) == 0) return "tcp://" + host + ":" + bound.substr(prefix.size());
  }
  return bound;
}

bool IsLoopbackEndpoint(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  const std::string address = endpoint.substr(6);
  const std::size_t colon = address.rfind(':');
  const std::string host = address.substr(0, colon);
  return host.rfind("127.", 0) == 0 || host == "localhost" || host == "[::1]";
}

}  // namespace galimo::wire
