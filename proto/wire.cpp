#include "proto/wire.hpp"

#include <bit>
#include <cmath>
#include <cstring>

#include <zmq.h>

namespace galimo::wire {
namespace {

constexpr std::size_t kMaxIdLength = 256;
constexpr int kMaxDatasets = 64;      // datasets one worker offers
constexpr int kMaxSequences = 10000;  // sequences over all of them

Status Missing(std::string_view body, std::string_view field) {
  return Status::Error(std::string(body) + ": missing or empty field '" + std::string(field) + "'");
}

Status Bad(std::string_view body, std::string_view field, std::string_view why) {
  return Status::Error(std::string(body) + ": field '" + std::string(field) + "' " +
                       std::string(why));
}

bool IsShortText(const std::string& s) { return !s.empty() && s.size() <= kMaxIdLength; }

Status ValidateTask(const Task& task);

Status ValidateHello(const WorkerHello& hello) {
  if (!IsShortText(hello.worker_id())) return Missing("hello", "worker_id");
  if (hello.session().size() > kMaxIdLength) return Bad("hello", "session", "is too long");
  if (!IsShortText(hello.pipeline_hash())) return Missing("hello", "pipeline_hash");
  if (!IsShortText(hello.evaluator())) return Missing("hello", "evaluator");
  if (hello.capacity() < 1 || hello.capacity() > kMaxBatch) {
    return Bad("hello", "capacity", "must be in [1, " + std::to_string(kMaxBatch) + "]");
  }
  if (hello.in_hand_size() > hello.capacity()) {
    return Bad("hello", "in_hand", "holds more tasks than its capacity");
  }
  for (const Task& task : hello.in_hand()) {
    if (Status valid = ValidateTask(task); !valid.ok()) return Bad("hello", "in_hand", valid.message());
  }
  if (hello.datasets_size() > kMaxDatasets) return Bad("hello", "datasets", "are too many");
  int sequences = 0;
  for (const DatasetInfo& dataset : hello.datasets()) {
    sequences += dataset.sequences_size();
    if (sequences > kMaxSequences) return Bad("hello", "datasets.sequences", "are too many");
    if (!IsShortText(dataset.name())) return Missing("hello", "datasets.name");
    for (const SequenceInfo& sequence : dataset.sequences()) {
      if (!IsShortText(sequence.name())) return Missing("hello", "datasets.sequences.name");
      if (!IsShortText(sequence.fingerprint())) {
        return Missing("hello", "datasets.sequences.fingerprint");
      }
      if (sequence.frames() < 1) return Bad("hello", "datasets.sequences.frames", "must be >= 1");
    }
  }
  return Status::Ok();
}

bool IsFiniteNonNegative(double v) { return std::isfinite(v) && v >= 0.0; }

Status ValidateErrors(const SequenceErrors& e) {
  if (!IsShortText(e.sequence())) return Missing("result", "errors.sequence");
  if (e.frames() < 0 || e.segments() < 0 || e.keyframes() < 0 || e.prior_fallbacks() < 0) {
    return Bad("result", "errors", "has a negative count");
  }
  if (e.has_t_err() && !IsFiniteNonNegative(e.t_err_pct())) {
    return Bad("result", "errors.t_err_pct", "must be finite and >= 0");
  }
  if (e.has_r_err() && !IsFiniteNonNegative(e.r_err_deg_per_m())) {
    return Bad("result", "errors.r_err_deg_per_m", "must be finite and >= 0");
  }
  if (e.has_ape() && !IsFiniteNonNegative(e.ape_rmse_m())) {
    return Bad("result", "errors.ape_rmse_m", "must be finite and >= 0");
  }
  return Status::Ok();
}

Status ValidateResult(const Result& result) {
  if (!IsShortText(result.job_id())) return Missing("result", "job_id");
  if (result.task_id() == 0) return Missing("result", "task_id");
  if (result.attempt() < 1) return Bad("result", "attempt", "must be >= 1");
  if (!IsShortText(result.worker_id())) return Missing("result", "worker_id");
  if (result.status() == RESULT_STATUS_UNSPECIFIED || !ResultStatus_IsValid(result.status())) {
    return Bad("result", "status", "must be ok, failed, timeout, rejected or error");
  }
  for (const std::string* poses : {&result.poses(), &result.ground_truth()}) {
    if (poses->size() % (12 * sizeof(double)) != 0) {
      return Bad("result", "poses", "must be 96 bytes per pose");
    }
  }
  if (result.status() == RESULT_STATUS_OK) {
    if (!result.has_errors()) return Missing("result", "errors");
    return ValidateErrors(result.errors());
  }
  return Status::Ok();
}

// A batch: 1 to kMaxBatch items, each valid.
template <class Items, class ValidateItem>
Status ValidateBatch(std::string_view body, const Items& items, ValidateItem&& validate) {
  if (items.empty()) return Missing(body, "items");
  if (items.size() > kMaxBatch) return Bad(body, "items", "are more than " + std::to_string(kMaxBatch));
  for (const auto& item : items) {
    if (Status valid = validate(item); !valid.ok()) return valid;
  }
  return Status::Ok();
}

Status ValidateHeartbeat(const Heartbeat& heartbeat) {
  if (!std::isfinite(heartbeat.progress()) || heartbeat.progress() < 0.0 ||
      heartbeat.progress() > 1.0) {
    return Bad("heartbeat", "progress", "must be in [0, 1]");
  }
  return Status::Ok();
}

Status ValidateTask(const Task& task) {
  if (!IsShortText(task.job_id())) return Missing("task", "job_id");
  if (task.task_id() == 0) return Missing("task", "task_id");
  if (task.attempt() < 1) return Bad("task", "attempt", "must be >= 1");
  if (!task.has_params()) return Missing("task", "params");
  const StatusOr<LimoParams> params = FromWire(task.params());
  if (!params.ok()) return Bad("task", "params", params.message());
  if (!IsShortText(task.dataset())) return Missing("task", "dataset");
  if (!IsShortText(task.sequence())) return Missing("task", "sequence");
  if (!IsKnownMetric(task.metric())) return Bad("task", "metric", "is not a known metric");
  if (!std::isfinite(task.timeout_s()) || task.timeout_s() < 0.0) {
    return Bad("task", "timeout_s", "must be finite and >= 0 (0: no limit)");
  }
  return Status::Ok();
}

}  // namespace

bool IsKnownMetric(std::string_view metric) {
  return metric == kMetricKittiTErr || metric == kMetricApeRmse;
}

StatusOr<Envelope> Decode(std::string_view bytes) {
  if (bytes.size() > kMaxMessageBytes) {
    return Status::Error("message of " + std::to_string(bytes.size()) + " bytes exceeds the " +
                         std::to_string(kMaxMessageBytes) + "-byte maximum");
  }
  Envelope envelope;
  if (!envelope.ParseFromArray(bytes.data(), static_cast<int>(bytes.size()))) {
    return Status::Error("undecodable protobuf (" + std::to_string(bytes.size()) + " bytes)");
  }
  if (envelope.body_case() == Envelope::BODY_NOT_SET) {
    return Status::Error("envelope without a body");
  }
  return envelope;
}

std::string Encode(const Envelope& envelope) {
  if (envelope.protocol_version() != 0) return envelope.SerializeAsString();
  Envelope copy = envelope;
  copy.set_protocol_version(kProtocolVersion);
  return copy.SerializeAsString();
}

Status CheckVersion(const Envelope& envelope) {
  if (envelope.protocol_version() == kProtocolVersion) return Status::Ok();
  return Status::Error("protocol version " + std::to_string(envelope.protocol_version()) +
                       " is not supported: this coordinator speaks version " +
                       std::to_string(kProtocolVersion));
}

Status ValidateFromWorker(const Envelope& envelope) {
  switch (envelope.body_case()) {
    case Envelope::kHello: return ValidateHello(envelope.hello());
    case Envelope::kReady:
      if (envelope.ready().free_slots() < 0) return Bad("ready", "free_slots", "must be >= 0");
      return Status::Ok();
    case Envelope::kHeartbeat: return ValidateHeartbeat(envelope.heartbeat());
    case Envelope::kResults:
      return ValidateBatch("results", envelope.results().results(), ValidateResult);
    case Envelope::kGoodbye: return Status::Ok();
    default:
      return Status::Error("a worker may not send '" + std::string(BodyName(envelope)) + "'");
  }
}

Status ValidateFromCoordinator(const Envelope& envelope) {
  switch (envelope.body_case()) {
    case Envelope::kWelcome:
      if (envelope.welcome().heartbeat_ms() < 1 || envelope.welcome().heartbeat_ms() > 600000) {
        return Bad("welcome", "heartbeat_ms", "must be in [1, 600000]");
      }
      return Status::Ok();
    case Envelope::kTasks: return ValidateBatch("tasks", envelope.tasks().tasks(), ValidateTask);
    case Envelope::kAbandon:
      if (envelope.abandon().task_id() == 0) return Missing("abandon", "task_id");
      return Status::Ok();
    case Envelope::kHeartbeat:
    case Envelope::kReject:
    case Envelope::kShutdown:
    case Envelope::kReconnect: return Status::Ok();
    default:
      return Status::Error("a coordinator may not send '" + std::string(BodyName(envelope)) + "'");
  }
}

Status ValidateControlRequest(const Envelope& envelope) {
  if (envelope.body_case() != Envelope::kControlRequest) {
    return Status::Error("the control socket takes control requests, not '" +
                         std::string(BodyName(envelope)) + "'");
  }
  if (envelope.control_request().request_case() == ControlRequest::REQUEST_NOT_SET) {
    return Status::Error("control request without a request");
  }
  return Status::Ok();
}

Params ToWire(const LimoParams& p) {
  Params out;
  out.set_outlier_rejection_quantile(p.outlier_rejection_quantile);
  out.set_max_number_landmarks_near_bin(p.max_number_landmarks_near_bin);
  out.set_max_number_landmarks_middle_bin(p.max_number_landmarks_middle_bin);
  out.set_max_number_landmarks_far_bin(p.max_number_landmarks_far_bin);
  out.set_shrubbery_weight(p.shrubbery_weight);
  return out;
}

StatusOr<LimoParams> FromWire(const Params& p) {
  const ParamValues values = {p.outlier_rejection_quantile(),
                              double(p.max_number_landmarks_near_bin()),
                              double(p.max_number_landmarks_middle_bin()),
                              double(p.max_number_landmarks_far_bin()), p.shrubbery_weight()};
  return FromValues(values);
}

void ResultToWire(const EvaluationResult& r, const std::string& sequence, Result* out) {
  switch (r.status) {
    case EvaluationStatus::kOk: out->set_status(RESULT_STATUS_OK); break;
    case EvaluationStatus::kFailed: out->set_status(RESULT_STATUS_FAILED); break;
    case EvaluationStatus::kTimeout: out->set_status(RESULT_STATUS_TIMEOUT); break;
    case EvaluationStatus::kRejected: out->set_status(RESULT_STATUS_REJECTED); break;
    case EvaluationStatus::kError: out->set_status(RESULT_STATUS_ERROR); break;
  }
  out->set_message(r.message);
  SequenceErrors& e = *out->mutable_errors();
  e.set_sequence(sequence);
  e.set_frames(r.frames);
  e.set_segments(r.segments);
  e.set_has_t_err(r.t_err_pct.has_value());
  e.set_t_err_pct(r.t_err_pct.value_or(0.0));
  e.set_has_r_err(r.r_err_deg_per_m.has_value());
  e.set_r_err_deg_per_m(r.r_err_deg_per_m.value_or(0.0));
  e.set_has_ape(r.ape_rmse_m.has_value());
  e.set_ape_rmse_m(r.ape_rmse_m.value_or(0.0));
  e.set_keyframes(r.keyframes);
  e.set_prior_fallbacks(r.prior_fallbacks);
  out->mutable_timings()->set_frontend_s(r.frontend_s);
  out->mutable_timings()->set_backend_s(r.backend_s);
  if (!r.poses.empty()) out->set_poses(PackPoses(r.poses));
  if (!r.ground_truth.empty()) out->set_ground_truth(PackPoses(r.ground_truth));
}

std::string PackPoses(const Trajectory& poses) {
  static_assert(std::endian::native == std::endian::little, "poses travel little-endian");
  std::string bytes(poses.size() * 12 * sizeof(double), '\0');
  char* at = bytes.data();
  for (const Eigen::Isometry3d& pose : poses) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c, at += sizeof(double)) {
        const double value = pose.matrix()(r, c);
        std::memcpy(at, &value, sizeof value);
      }
    }
  }
  return bytes;
}

StatusOr<Trajectory> UnpackPoses(std::string_view bytes) {
  constexpr std::size_t kPoseBytes = 12 * sizeof(double);
  if (bytes.size() % kPoseBytes != 0) {
    return Status::Error("poses: " + std::to_string(bytes.size()) + " bytes is no multiple of 96");
  }
  Trajectory poses(bytes.size() / kPoseBytes, Eigen::Isometry3d::Identity());
  const char* at = bytes.data();
  for (Eigen::Isometry3d& pose : poses) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c, at += sizeof(double)) std::memcpy(&pose.matrix()(r, c), at, sizeof(double));
    }
  }
  return poses;
}

EvaluationResult ResultFromWire(const Result& result) {
  EvaluationResult r;
  switch (result.status()) {
    case RESULT_STATUS_OK: r.status = EvaluationStatus::kOk; break;
    case RESULT_STATUS_TIMEOUT: r.status = EvaluationStatus::kTimeout; break;
    case RESULT_STATUS_REJECTED: r.status = EvaluationStatus::kRejected; break;
    case RESULT_STATUS_ERROR: r.status = EvaluationStatus::kError; break;
    default: r.status = EvaluationStatus::kFailed; break;
  }
  r.message = result.message();
  const SequenceErrors& e = result.errors();
  r.frames = e.frames();
  r.segments = e.segments();
  if (e.has_t_err()) r.t_err_pct = e.t_err_pct();
  if (e.has_r_err()) r.r_err_deg_per_m = e.r_err_deg_per_m();
  if (e.has_ape()) r.ape_rmse_m = e.ape_rmse_m();
  r.keyframes = e.keyframes();
  r.prior_fallbacks = e.prior_fallbacks();
  r.frontend_s = result.timings().frontend_s();
  r.backend_s = result.timings().backend_s();
  if (StatusOr<Trajectory> poses = UnpackPoses(result.poses()); poses.ok()) r.poses = std::move(*poses);
  if (StatusOr<Trajectory> gt = UnpackPoses(result.ground_truth()); gt.ok()) r.ground_truth = std::move(*gt);
  return r;
}

std::string_view BodyName(const Envelope& envelope) {
  switch (envelope.body_case()) {
    case Envelope::kHello: return "hello";
    case Envelope::kWelcome: return "welcome";
    case Envelope::kReject: return "reject";
    case Envelope::kReady: return "ready";
    case Envelope::kHeartbeat: return "heartbeat";
    case Envelope::kTasks: return "tasks";
    case Envelope::kResults: return "results";
    case Envelope::kGoodbye: return "goodbye";
    case Envelope::kShutdown: return "shutdown";
    case Envelope::kReconnect: return "reconnect";
    case Envelope::kControlRequest: return "control_request";
    case Envelope::kControlReply: return "control_reply";
    case Envelope::kAbandon: return "abandon";
    case Envelope::BODY_NOT_SET: return "nothing";
  }
  return "unknown";
}

}  // namespace galimo::wire

namespace galimo::wire {

std::string PosesToText(const Trajectory& poses) {
  const std::string bytes = PackPoses(poses);  // 96 bytes a pose: a multiple of 4, as Z85 needs
  std::string text(bytes.size() / 4 * 5 + 1, '\0');
  zmq_z85_encode(text.data(), reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  text.pop_back();
  return text;
}

StatusOr<Trajectory> PosesFromText(std::string_view text) {
  if (text.size() % 5 != 0) {
    return Status::Error("poses: " + std::to_string(text.size()) + " characters is no multiple of 5");
  }
  const std::string terminated(text);
  std::string bytes(text.size() / 5 * 4, '\0');
  if (!bytes.empty() &&
      !zmq_z85_decode(reinterpret_cast<std::uint8_t*>(bytes.data()), terminated.c_str())) {
    return Status::Error("poses: not Z85 text");
  }
  return UnpackPoses(bytes);
}

}  // namespace galimo::wire
