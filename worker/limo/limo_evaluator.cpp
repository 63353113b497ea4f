#include "worker/limo/limo_evaluator.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <utility>

#include <spdlog/spdlog.h>

#include "common/hash.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/metrics/odometry_metrics.hpp"
#include "worker/limo/frontend.hpp"
#include "worker/limo/track_cache.hpp"

namespace galimo {
namespace {

// Bump when a change of the backend code changes its poses.
constexpr const char* kPipelineVersion = "limo-v5";

// A diverged run is the chromosome's (any worker reproduces it); bad tracks are this machine's
// data; a stopped run hit the caller's time limit.
EvaluationStatus OutcomeOf(BackendStatus status) {
  switch (status) {
    case BackendStatus::kOk: return EvaluationStatus::kOk;
    case BackendStatus::kDiverged: return EvaluationStatus::kFailed;
    case BackendStatus::kStopped: return EvaluationStatus::kTimeout;
    case BackendStatus::kBadInput: break;
  }
  return EvaluationStatus::kError;
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

EvaluationResult Outcome(EvaluationStatus status, std::string message) {
  EvaluationResult result;
  result.status = status;
  result.message = std::move(message);
  return result;
}

// This machine failed (a file, the cache, memory), not the chromosome: retried elsewhere.
EvaluationResult MachineError(std::string message) {
  return Outcome(EvaluationStatus::kError, std::move(message));
}

// Both metrics of the scored trajectory against the ground truth.
void Score(const Trajectory& ground_truth, const Trajectory& poses, EvaluationResult& result) {
  const StatusOr<KittiErrors> kitti = ComputeKittiErrors(ground_truth, poses);
  const StatusOr<double> ape = ComputeApeRmse(ground_truth, poses, Alignment::kSe3);
  if (!kitti.ok() || !ape.ok()) {
    result.status = EvaluationStatus::kFailed;
    result.message = !kitti.ok() ? kitti.message() : ape.message();
    return;
  }
  result.segments = kitti->segments;
  result.t_err_pct = kitti->t_err_pct;
  result.r_err_deg_per_m = kitti->r_err_deg_per_m;
  result.ape_rmse_m = *ape;
  if (kitti->segments == 0) result.message = "no 100 m segment: the KITTI error is undefined";
}

}  // namespace

struct LimoEvaluator::Loaded {
  std::filesystem::path root;
  std::string name;
  std::string fingerprint;
  FrontendSequence tracks;
};

LimoEvaluator::LimoEvaluator(LimoEvaluatorOptions options) : options_(std::move(options)) {}

std::string LimoEvaluator::pipeline_hash() const {
  return std::string(kPipelineVersion) + "-" +
         Fnv1aHex(FrontendOptionsFingerprint(options_.frontend) + "|" +
                   BackendOptionsFingerprint(options_.backend) + "|" +
                   std::string(NameOf(kPoseOutputNames, options_.output)));
}

EvaluationResult LimoEvaluator::Evaluate(const EvaluationRequest& request,
                                         const ProgressCallback& progress) {
  return EvaluateDetailed(request, progress).result;
}

LimoEvaluation LimoEvaluator::EvaluateDetailed(const EvaluationRequest& request,
                                               const ProgressCallback& progress) {
  try {
    return EvaluateOrThrow(request, progress);
  } catch (const std::exception& e) {  // e.g. std::bad_alloc: this machine, not the chromosome
    LimoEvaluation evaluation;
    evaluation.result = MachineError("sequence " + request.sequence + ": " + e.what());
    return evaluation;
  }
}

LimoEvaluation LimoEvaluator::EvaluateOrThrow(const EvaluationRequest& request,
                                              const ProgressCallback& progress) {
  LimoEvaluation evaluation;
  EvaluationResult& result = evaluation.result;
  std::string why;
  if (!options_.backend.IsValid(&why)) {
    result = MachineError("invalid backend options: " + why);
    return evaluation;
  }
  if (Status valid = ValidateParams(request.params); !valid.ok()) {
    result = Outcome(EvaluationStatus::kFailed, "invalid parameters: " + valid.message());
    return evaluation;
  }
  StatusOr<KittiSequence> sequence = KittiSequence::Open(request.dataset_root, request.sequence);
  if (!sequence.ok()) {
    result = MachineError(sequence.message());
    return evaluation;
  }
  if (!sequence->has_ground_truth()) {
    result = MachineError("sequence " + request.sequence + " of " + request.dataset_root +
                          " has no poses/" + request.sequence + ".txt to score against");
    return evaluation;
  }
  const bool cached = loaded_ && loaded_->root == sequence->root() &&
                      loaded_->name == sequence->name() &&
                      loaded_->fingerprint == sequence->fingerprint();
  if (!cached) {
    StatusOr<FrontendLoad> load = LoadOrBuildFrontend(*sequence, options_.frontend, options_.cache_dir);
    if (!load.ok()) {
      result = MachineError(load.message());
      return evaluation;
    }
    result.frontend_s = load->seconds;
    loaded_ = std::make_shared<Loaded>(Loaded{sequence->root(), sequence->name(),
                                              sequence->fingerprint(), std::move(load->tracks)});
  }
  const int frames = static_cast<int>(loaded_->tracks.frames.size());
  const auto keep_going = [&progress, frames](int frame) {
    return !progress || progress(0.1 + 0.9 * frame / std::max(frames, 1));
  };
  const auto start = std::chrono::steady_clock::now();
  const BackendResult backend =
      RunBackend(loaded_->tracks, request.params, options_.backend, keep_going);
  result.backend_s = SecondsSince(start);
  result.frames = static_cast<int>(loaded_->tracks.frames.size());
  result.keyframes = static_cast<int>(backend.keyframes.size());
  result.prior_fallbacks = backend.prior_fallbacks();
  evaluation.prior_kinds = backend.prior_kinds;
  evaluation.backend_fps = result.backend_s > 0 ? result.frames / result.backend_s : 0.0;
  evaluation.poses = backend.poses(options_.output);
  if (backend.status != BackendStatus::kOk) {
    result.status = OutcomeOf(backend.status);
    result.message = std::string(ToString(backend.status)) + ": " + backend.message;
    spdlog::info("limo {}: {}", request.sequence, result.message);
    return evaluation;
  }
  result.status = EvaluationStatus::kOk;
  Score(sequence->ground_truth(), evaluation.poses, result);
  if (request.with_poses) {
    result.poses = evaluation.poses;
    result.ground_truth = sequence->ground_truth();
  }
  if (!loaded_->tracks.has_labels && result.message.empty()) {
    result.message = "no labels_0: every landmark is ordinary, shrubbery_weight has no effect";
  }
  return evaluation;
}

std::unique_ptr<Evaluator> MakeLimoEvaluator(const LimoEvaluatorOptions& options) {
  return std::make_unique<LimoEvaluator>(options);
}

}  // namespace galimo
