#include <filesystem>

#include <gtest/gtest.h>

#include "worker/service/analytic_evaluator.hpp"
#include "worker/service/evaluator_factory.hpp"
#include "worker/service/worker_dataset.hpp"

namespace galimo {
namespace {

TEST(Analytic, OptimumIsTheMinimumAndDiffersPerSequence) {
  for (const std::string sequence : {"00", "01", "04"}) {
    const AnalyticOptimum optimum = AnalyticOptimumOf(sequence);
    const EvaluationResult at = AnalyticErrors(optimum.params, sequence);
    EXPECT_DOUBLE_EQ(*at.t_err_pct, optimum.base_error_pct);
    EXPECT_EQ(at.status, EvaluationStatus::kOk);
    const EvaluationResult stock = AnalyticErrors(LimoParams{}, sequence);
    EXPECT_GT(*stock.t_err_pct, *at.t_err_pct);
    EXPECT_GT(*stock.ape_rmse_m, *at.ape_rmse_m);
  }
  EXPECT_NE(AnalyticOptimumOf("00").params, AnalyticOptimumOf("01").params);
}

TEST(Analytic, DeterministicAndDelayed) {
  AnalyticEvaluator evaluator({.delay_ms = 20});
  double last_progress = 0.0;
  const EvaluationRequest request{"kitti", "", "04", LimoParams{}};
  const EvaluationResult a = evaluator.Evaluate(request, [&](double f) {
    last_progress = f;
    return true;
  });
  const EvaluationResult b = evaluator.Evaluate(request, nullptr);
  EXPECT_EQ(*a.t_err_pct, *b.t_err_pct);
  EXPECT_EQ(last_progress, 1.0);
  EXPECT_GE(a.backend_s, 0.015);
}

TEST(EvaluatorFactory, NamesAndSpecsAreChecked) {
  auto limo = MakeEvaluator("limo", std::filesystem::temp_directory_path() / "galimo-factory-cache");
  ASSERT_TRUE(limo.ok()) << limo.message();
  EXPECT_EQ((*limo)->name(), "limo");
  EXPECT_NE((*limo)->pipeline_hash(), AnalyticEvaluator({}).pipeline_hash());
  EXPECT_TRUE(MakeEvaluator("analytic", "").ok());
  EXPECT_TRUE(MakeEvaluator("analytic:5", "").ok());
  EXPECT_FALSE(MakeEvaluator("analytic:x", "").ok());
  EXPECT_FALSE(MakeEvaluator("analytic5", "").ok());
  EXPECT_FALSE(MakeEvaluator("magic", "").ok());
}

TEST(WorkerDataset, VirtualAndKittiDatasets) {
  StatusOr<WorkerDataset> v = LoadWorkerDataset("kitti=virtual:04=271,01=1101");
  ASSERT_TRUE(v.ok()) << v.message();
  ASSERT_EQ(v->sequences.size(), 2u);
  EXPECT_EQ(v->Find("01")->frames, 1101);
  EXPECT_NE(v->Find("04")->fingerprint, LoadWorkerDataset("kitti=virtual:04=272")->Find("04")->fingerprint);
  EXPECT_FALSE(LoadWorkerDataset("kitti=virtual:04").ok());
  EXPECT_FALSE(LoadWorkerDataset("kitti").ok());
  EXPECT_FALSE(LoadWorkerDataset("kitti=/nonexistent/galimo").ok());
}

}  // namespace
}  // namespace galimo
