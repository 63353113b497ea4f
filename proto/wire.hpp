#pragma once
// Framing and validation of galimo's wire messages (glue: protobuf in, checked values out).
//
// Every message a peer sends goes through Decode + one Validate* before anything uses it: the
// size is bounded, the protobuf must parse, the envelope must name our protocol version and carry
// a body of the kind this socket expects, and every field that body needs must be present and in
// range. A failed check returns a Status naming the field; callers drop the message and log.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "common/geometry.hpp"
#include "common/params/limo_params.hpp"
#include "common/status.hpp"
#include "proto/galimo.pb.h"
#include "common/evaluation/evaluation.hpp"

namespace galimo::wire {

// 3: tasks and results travel in batches (Tasks, Results) in place of one per message.
inline constexpr std::uint32_t kProtocolVersion = 3;
// Hard maximum of one message [bytes]; also set as ZMQ_MAXMSGSIZE on every socket.
inline constexpr std::size_t kMaxMessageBytes = 1 << 20;
// Most tasks or results in one batch (the largest capacity a worker may announce).
inline constexpr int kMaxBatch = 1024;

// The metrics and fitness definitions the protocol knows.
inline constexpr std::string_view kMetricKittiTErr = "kitti_t_err";
inline constexpr std::string_view kMetricApeRmse = "ape_rmse";
bool IsKnownMetric(std::string_view metric);

// Parses one frame. Fails on oversize, undecodable bytes or an envelope without a body. The
// version is NOT checked here, so the caller can answer a wrong version with a Reject.
StatusOr<Envelope> Decode(std::string_view bytes);
std::string Encode(const Envelope& envelope);  // sets protocol_version when it is 0

Status CheckVersion(const Envelope& envelope);

// What a worker may send to the coordinator (hello, ready, heartbeat, results, goodbye).
Status ValidateFromWorker(const Envelope& envelope);
// What the coordinator may send to a worker (welcome, reject, heartbeat, tasks, abandon,
// shutdown, reconnect).
Status ValidateFromCoordinator(const Envelope& envelope);
// A control client's request (exactly one request kind set).
Status ValidateControlRequest(const Envelope& envelope);

// Parameters on the wire and back; FromWire checks every bound (message names the field).
Params ToWire(const LimoParams& params);
StatusOr<LimoParams> FromWire(const Params& params);

// A worker's evaluation on the wire and back (the sequence's errors, timings, status, and the
// trajectories when it carries them).
void ResultToWire(const EvaluationResult& result, const std::string& sequence, Result* out);
EvaluationResult ResultFromWire(const Result& result);

// Poses as 12 little-endian float64 each (the rows of [R|t]): exact, and compact enough to travel
// with a result. Unpack fails on a size that is no multiple of 96 bytes.
std::string PackPoses(const Trajectory& poses);
StatusOr<Trajectory> UnpackPoses(std::string_view bytes);
// Packed poses as text for JSON documents (ZeroMQ's Z85, 5 characters per 4 bytes), and back;
// decoding fails on a length that is no multiple of 5 or a character outside Z85.
std::string PosesToText(const Trajectory& poses);
StatusOr<Trajectory> PosesFromText(std::string_view text);

std::string_view BodyName(const Envelope& envelope);  // "hello", "tasks", ... for log lines

// Cuts `items` into envelopes of at most kMaxBatch items and about kMaxMessageBytes / 2 bytes
// each (an item larger than that travels alone), in order. `add` appends one item to an envelope.
template <class Item, class Add>
std::vector<Envelope> Batches(const std::vector<Item>& items, Add&& add) {
  std::vector<Envelope> batches;
  std::size_t bytes = 0;
  int count = 0;
  for (const Item& item : items) {
    const std::size_t size = item.ByteSizeLong();
    if (batches.empty() || count == kMaxBatch || (count > 0 && bytes + size > kMaxMessageBytes / 2)) {
      batches.emplace_back();
      bytes = 0;
      count = 0;
    }
    add(batches.back(), item);
    bytes += size;
    ++count;
  }
  return batches;
}

}  // namespace galimo::wire
