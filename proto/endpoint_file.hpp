#pragma once
// Where a coordinator can be reached. `galimo coordinator --endpoint-file PATH` writes it once its
// sockets are bound (so a port the OS chose, `tcp://127.0.0.1:*`, is known), workers given
// `--coordinator-file PATH` and the CLI read it, and workers read it again before every
// reconnect, so a coordinator that restarted on another node or port is found again (a Slurm
// job, docs/design.md "Protocol and the life of a task"). Text, one `key=value` per line:
//   worker=tcp://node17:40123
//   control=tcp://node17:40124
//   public_key=<Z85, 40 characters>      (only when the coordinator uses CURVE keys)
//   host=node17
//   pid=4711
// Written atomically (temporary file + rename); removed when the coordinator exits cleanly.

#include <cstdint>
#include <filesystem>
#include <string>

#include "common/status.hpp"

namespace galimo::wire {

struct CoordinatorEndpoints {
  std::string worker;      // endpoint the workers connect to
  std::string control;     // endpoint of the control socket (CLI, dashboard)
  std::string public_key;  // the coordinator's CURVE public key (Z85); empty without keys
  std::string host;        // the machine that wrote the file
  std::int64_t pid = 0;    // the coordinator's process id there
};

Status WriteEndpointFile(const std::filesystem::path& file, const CoordinatorEndpoints& endpoints);

// Errors name the file and the line: missing, unreadable, a line without '=', an unknown key, no
// worker or control endpoint.
StatusOr<CoordinatorEndpoints> ReadEndpointFile(const std::filesystem::path& file);

// A bound endpoint as peers on other machines reach it: "tcp://0.0.0.0:P" and "tcp://*:P" become
// "tcp://<host>:P"; any other endpoint is returned as it is.
std::string AdvertisedEndpoint(const std::string& bound, const std::string& host);

// Whether only this machine can reach `endpoint`: tcp:// on 127.0.0.0/8, localhost or [::1],
// and ipc:// or inproc://. Wildcards (tcp://*:P, tcp://0.0.0.0:P), host names and interface
// addresses are not loopback.
bool IsLoopbackEndpoint(const std::string& endpoint);

}  // namespace galimo::wire
