// End to end (label e2e): `galimo synth` writes a short urban sequence, the limo evaluator builds
// its frontend cache, runs the backend and scores it. Needs the built `galimo` executable.

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "worker/limo/limo_evaluator.hpp"

namespace galimo {
namespace {

namespace fs = std::filesystem;

class LimoEvaluatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() / ("galimo_backend_e2e_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    const std::string command = std::string(GALIMO_BINARY) + " synth --out " + (*root_ / "data").string() +
                                " --sequence 07 --scenario urban --frames 40 --threads 2 > /dev/null 2>&1";
    synth_exit_ = std::system(command.c_str());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }

  static LimoEvaluatorOptions Options() {
    LimoEvaluatorOptions options;
    options.cache_dir = *root_ / "cache";
    return options;
  }
  static EvaluationRequest Request(const LimoParams& params = {}) {
    return {"synth", (*root_ / "data").string(), "07", params};
  }

  static fs::path* root_;
  static int synth_exit_;
};

fs::path* LimoEvaluatorTest::root_ = nullptr;
int LimoEvaluatorTest::synth_exit_ = -1;

TEST_F(LimoEvaluatorTest, ScoresAGeneratedSequenceAndReusesTheCache) {
  ASSERT_EQ(synth_exit_, 0);
  LimoEvaluator evaluator(Options());
  const LimoEvaluation first = evaluator.EvaluateDetailed(Request(), {});
  ASSERT_EQ(first.result.status, EvaluationStatus::kOk) << first.result.message;
  EXPECT_EQ(first.result.frames, 40);
  ASSERT_EQ(first.poses.size(), 40u);
  ASSERT_TRUE(first.result.ape_rmse_m.has_value());
  EXPECT_LT(*first.result.ape_rmse_m, 2.0);  // ~40 m of urban driving
  EXPECT_GT(first.result.keyframes, 5);
  EXPECT_GT(first.result.frontend_s, 0.0);
  // Second task on the same sequence: the frontend stays in memory, the poses are bit-identical.
  const LimoEvaluation second = evaluator.EvaluateDetailed(Request(), {});
  EXPECT_EQ(second.result.frontend_s, 0.0);
  for (std::size_t i = 0; i < first.poses.size(); ++i) {
    ASSERT_EQ(0, std::memcmp(first.poses[i].data(), second.poses[i].data(), 16 * sizeof(double))) << i;
  }
  // A fresh evaluator (a new worker) reads the cache from disk and gets the same poses.
  LimoEvaluator fresh(Options());
  const LimoEvaluation third = fresh.EvaluateDetailed(Request(), {});
  ASSERT_EQ(third.poses.size(), first.poses.size());
  EXPECT_EQ(0, std::memcmp(first.poses.back().data(), third.poses.back().data(), 16 * sizeof(double)));
  EXPECT_EQ(evaluator.pipeline_hash(), fresh.pipeline_hash());
}

TEST_F(LimoEvaluatorTest, DivergingParametersEndWithAStatus) {
  ASSERT_EQ(synth_exit_, 0);
  LimoParams bad;
  bad.outlier_rejection_quantile = 0.01;
  bad.max_number_landmarks_near_bin = bad.max_number_landmarks_middle_bin = bad.max_number_landmarks_far_bin = 0;
  LimoEvaluator evaluator(Options());
  const LimoEvaluation e = evaluator.EvaluateDetailed(Request(bad), {});
  EXPECT_TRUE(e.result.status == EvaluationStatus::kOk || e.result.status == EvaluationStatus::kFailed);
  EXPECT_EQ(e.poses.size(), 40u);
  EXPECT_EQ(e.result.status == EvaluationStatus::kFailed, !e.result.ape_rmse_m.has_value());
}

// What the machine lacks (a sequence, a usable cache, sane options) is a machine error, retried
// on another worker; a chromosome out of range is the chromosome's failure.
TEST_F(LimoEvaluatorTest, MachineErrorsAndChromosomeFailuresAreToldApart) {
  LimoEvaluator evaluator(Options());
  EvaluationRequest request = Request();
  request.sequence = "99";
  const EvaluationResult r = evaluator.Evaluate(request, {});
  EXPECT_EQ(r.status, EvaluationStatus::kError);
  EXPECT_NE(r.message.find("99"), std::string::npos) << r.message;
  BackendOptions bad;
  bad.ba.max_iterations = 0;
  LimoEvaluatorOptions options = Options();
  options.backend = bad;
  EXPECT_NE(LimoEvaluator(options).pipeline_hash(), evaluator.pipeline_hash());
  const EvaluationResult misconfigured = LimoEvaluator(options).Evaluate(Request(), {});
  EXPECT_EQ(misconfigured.status, EvaluationStatus::kError);
  EXPECT_NE(misconfigured.message.find("max_iterations"), std::string::npos) << misconfigured.message;
  LimoEvaluatorOptions unusable_cache = Options();
  unusable_cache.cache_dir = "/proc/galimo-no-cache-here";
  const EvaluationResult no_cache = LimoEvaluator(unusable_cache).Evaluate(Request(), {});
  EXPECT_EQ(no_cache.status, EvaluationStatus::kError) << no_cache.message;
  EvaluationRequest out_of_range = Request();
  out_of_range.params.outlier_rejection_quantile = 1.5;
  EXPECT_EQ(evaluator.Evaluate(out_of_range, {}).status, EvaluationStatus::kFailed);
}

TEST_F(LimoEvaluatorTest, AProgressCallbackThatSaysStopEndsTheEvaluationAsATimeout) {
  LimoEvaluator evaluator(Options());
  (void)evaluator.Evaluate(Request(), {});  // cache built
  int calls = 0;
  const EvaluationResult r = evaluator.Evaluate(Request(), [&calls](double) { return ++calls < 5; });
  EXPECT_EQ(r.status, EvaluationStatus::kTimeout) << r.message;
  EXPECT_EQ(calls, 5);
}

}  // namespace
}  // namespace galimo
