// `galimo bench scaling` as a user runs it: the real executable with small sizes. These check what
// the bench reports and that it cleans up, never how fast anything is (speed figures come from the
// benches themselves, on an idle machine).

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/run_command.hpp"

namespace galimo {
namespace {

using ::galimo::testing::Describe;
using ::galimo::testing::RunChild;
using nlohmann::json;

testing::CommandResult Galimo(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {GALIMO_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunChild(argv, 120000);
}

TEST(BenchScaling, CoordinatorReportsEveryPopulationAndWorkerCount) {
  const std::vector<std::string> args = {"bench", "scaling", "coordinator", "--populations", "6,20",
                                         "--workers", "1,3", "--generations", "3", "--json"};
  const testing::CommandResult r = Galimo(args);
  ASSERT_EQ(r.exit_code, 0) << Describe(args, r);
  const json out = json::parse(r.out);
  ASSERT_EQ(out["runs"].size(), 4u);
  for (const json& run : out["runs"]) {
    // Two sequences per chromosome; the elite (and any repeat) is a cache hit, not a task.
    EXPECT_GT(run["tasks_per_generation"].get<double>(), 0.0);
    EXPECT_LE(run["tasks_per_generation"].get<double>(), 2.0 * (run["population"].get<int>() - 1));
    EXPECT_EQ(run["generations_timed"].get<int>(), 2);
    EXPECT_GT(run["generation_s"].get<double>(), 0.0);
    EXPECT_GT(run["coordinator_peak_rss_mb"].get<double>(), 1.0);
  }
  EXPECT_EQ(out["runs"][3]["workers"], 3);
  EXPECT_EQ(out["runs"][3]["population"], 20);
}

TEST(BenchScaling, ClusterCountsEveryEvaluationAndEachWorkersBusyTime) {
  const std::string job = std::string(GALIMO_SOURCE_DIR) + "/configs/jobs/analytic-smoke.yaml";
  const std::vector<std::string> args = {"bench", "scaling", "cluster", "--job", job, "--dataset",
                                         "kitti=virtual:04=271,01=1101,00=4541", "--evaluator",
                                         "analytic:5", "--workers", "2", "--json"};
  const testing::CommandResult r = Galimo(args);
  ASSERT_EQ(r.exit_code, 0) << Describe(args, r);
  const json out = json::parse(r.out);
  EXPECT_GT(out["evaluations"].get<int>(), 50);
  ASSERT_EQ(out["per_worker"].size(), 2u);
  double busy_s = 0.0;
  for (const json& w : out["per_worker"]) busy_s += w["busy_s"].get<double>();
  // Every evaluation sleeps 5 ms on its worker, so the busy time is at least that much each.
  EXPECT_GE(busy_s, 0.005 * out["evaluations"].get<int>());
  EXPECT_GT(out["utilisation"].get<double>(), 0.0);
  EXPECT_LE(out["utilisation"].get<double>(), 1.0);
}

TEST(BenchScaling, AJobFileThatCannotBeReadIsAUsageError) {
  const std::vector<std::string> args = {"bench", "scaling", "cluster", "--job", "/nonexistent/job.yaml",
                                         "--dataset", "kitti=virtual:04=10"};
  const testing::CommandResult r = Galimo(args);
  EXPECT_EQ(r.exit_code, 2) << Describe(args, r);
  EXPECT_NE(r.err.find("/nonexistent/job.yaml"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace galimo
