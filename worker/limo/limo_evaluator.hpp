#pragma once
// The `limo` evaluator (glue): one task = one sequence and one parameter set. Opens the KITTI
// sequence, loads (or builds once) its frontend cache, runs the pure backend, and scores the
// poses against poses/NN.txt with the KITTI devkit metric and the SE(3)-aligned APE.
// The last frontend result stays in memory, so a worker evaluating many candidates on one
// sequence reads its cache once.

#include <array>
#include <filesystem>
#include <memory>
#include <string>

#include "common/geometry.hpp"
#include "worker/backend/backend.hpp"
#include "worker/frontend/frontend_options.hpp"
#include "common/evaluation/evaluation.hpp"

namespace galimo {

struct LimoEvaluatorOptions {
  std::filesystem::path cache_dir = "frontend-cache";  // frontend track caches (created)
  FrontendOptions frontend;                            // must match the cache to reuse it
  BackendOptions backend;                              // everything but the five tuned values
  PoseOutput output = PoseOutput::kOnline;             // which trajectory is scored
};

// Everything one evaluation produced, for `galimo evaluate` (the Evaluator interface returns
// only `result`).
struct LimoEvaluation {
  EvaluationResult result;
  Trajectory poses;  // the scored trajectory (N poses; empty when the sequence could not be read)
  std::array<int, kNumPriorKinds> prior_kinds{};
  double backend_fps = 0.0;  // frames / backend_s
};

class LimoEvaluator final : public Evaluator {
 public:
  explicit LimoEvaluator(LimoEvaluatorOptions options);

  std::string name() const override { return "limo"; }
  // "limo-v3-" + a digest of the frontend and backend option fingerprints and the output kind.
  std::string pipeline_hash() const override;
  EvaluationResult Evaluate(const EvaluationRequest& request,
                            const ProgressCallback& progress) override;

  // Evaluate with every detail. Never throws.
  LimoEvaluation EvaluateDetailed(const EvaluationRequest& request, const ProgressCallback& progress);

 private:
  struct Loaded;
  LimoEvaluation EvaluateOrThrow(const EvaluationRequest& request, const ProgressCallback& progress);

  LimoEvaluatorOptions options_;
  std::shared_ptr<Loaded> loaded_;  // the last loaded sequence (root, name, fingerprint, tracks)
};

std::unique_ptr<Evaluator> MakeLimoEvaluator(const LimoEvaluatorOptions& options);

}  // namespace galimo
