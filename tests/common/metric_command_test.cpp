// `galimo metric` and `galimo bench metric` as a user runs them: the real executable, its exit
// codes, its JSON and its error messages.

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/kitti/kitti_dataset.hpp"
#include "tests/common/temp_dir.hpp"

namespace galimo {
namespace {
using ::galimo::testing::TempDir;

struct ProcessResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string Quote(const std::string& s) {
  std::string quoted = "'";
  quoted += s;
  quoted += '\'';
  return quoted;
}

ProcessResult RunGalimo(const std::vector<std::string>& args, const TempDir& temp) {
  const std::string err_file = (temp.path() / "stderr.txt").string();
  std::string command = Quote(GALIMO_BINARY);
  for (const std::string& a : args) {
    command += ' ';
    command += Quote(a);
  }
  command += " 2>";
  command += Quote(err_file);
  ProcessResult run;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return run;
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) run.out.append(buffer, n);
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_file);
  run.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  return run;
}

std::string Gt(const std::string& sequence) {
  return std::string(GALIMO_FIXTURES_DIR) + "/kitti/gt_poses/" + sequence + ".txt";
}

nlohmann::json ParseJson(const ProcessResult& run) {
  nlohmann::json document = nlohmann::json::parse(run.out, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(document.is_discarded()) << run.out;
  return document;
}

TEST(MetricCommand, GroundTruthAgainstItselfAsJson) {
  TempDir temp;
  const ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--est", Gt("04"), "--json"}, temp);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = ParseJson(run);
  for (const char* key : {"t_err_pct", "r_err_deg_per_m", "ape_rmse_m", "segments", "frames", "per_length"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_FALSE(j.contains("sequences")) << "only with several sequences";
  EXPECT_EQ(j["frames"], 271);
  EXPECT_EQ(j["segments"], 43);
  EXPECT_LT(j["t_err_pct"].get<double>(), 1e-9);
  EXPECT_LT(j["ape_rmse_m"].get<double>(), 1e-9);
  EXPECT_EQ(j["per_length"]["100"]["n"], 21);
  EXPECT_EQ(j["per_length"]["300"]["n"], 7);
  EXPECT_EQ(j["per_length"]["400"]["n"], 0);
  EXPECT_TRUE(j["per_length"]["400"]["t_err_pct"].is_null());
  EXPECT_EQ(j["per_length"].size(), 8u);
}

TEST(MetricCommand, SeveralSequencesPoolSegmentsAndAverageApe) {
  TempDir temp;
  StatusOr<Trajectory> gt = ReadPoses(Gt("04"));
  ASSERT_TRUE(gt.ok());
  Trajectory shifted = *gt;
  for (Eigen::Isometry3d& pose : shifted) pose.translation().x() += 2.0;  // APE 2 m without alignment
  const std::string est = (temp.path() / "04_shifted.txt").string();
  ASSERT_TRUE(WritePoses(est, shifted).ok());
  const ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--est", est, "--gt", Gt("03"), "--est",
                             Gt("03"), "--align", "none", "--json"},
                            temp);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = ParseJson(run);
  EXPECT_EQ(j["segments"], 43 + 184);
  EXPECT_EQ(j["frames"], 271 + 801);
  ASSERT_EQ(j["sequences"].size(), 2u);
  EXPECT_EQ(j["sequences"][0]["est"], est);
  EXPECT_EQ(j["sequences"][1]["segments"], 184);
  EXPECT_NEAR(j["sequences"][0]["ape_rmse_m"].get<double>(), 2.0, 1e-9);
  EXPECT_NEAR(j["ape_rmse_m"].get<double>(), 1.0, 1e-9);  // mean of 2 and 0
  for (const char* key : {"gt", "est", "frames", "segments", "t_err_pct", "r_err_deg_per_m", "ape_rmse_m"}) {
    EXPECT_TRUE(j["sequences"][1].contains(key)) << key;
  }
}

TEST(MetricCommand, ShortTrajectoryGivesNullErrors) {
  TempDir temp;
  StatusOr<Trajectory> gt = ReadPoses(Gt("04"));
  ASSERT_TRUE(gt.ok());
  const Trajectory first_50(gt->begin(), gt->begin() + 50);  // about 70 m
  const std::string file = (temp.path() / "short.txt").string();
  ASSERT_TRUE(WritePoses(file, first_50).ok());
  const ProcessResult run = RunGalimo({"metric", "--gt", file, "--est", file, "--json"}, temp);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = ParseJson(run);
  EXPECT_EQ(j["segments"], 0);
  EXPECT_TRUE(j["t_err_pct"].is_null());
  EXPECT_TRUE(j["r_err_deg_per_m"].is_null());
  EXPECT_TRUE(j["ape_rmse_m"].is_number());
}

TEST(MetricCommand, HumanReadableTableWithoutJson) {
  TempDir temp;
  const ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--est", Gt("04")}, temp);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("t_err"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("300 m"), std::string::npos) << run.out;
  EXPECT_TRUE(nlohmann::json::parse(run.out, nullptr, false).is_discarded());
}

TEST(MetricCommand, UnreadableFileIsAFailureNamingTheFile) {
  TempDir temp;
  const std::string missing = (temp.path() / "no_such_poses.txt").string();
  ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--est", missing}, temp);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("no_such_poses.txt"), std::string::npos) << run.err;

  const std::string broken = (temp.path() / "broken.txt").string();
  std::ofstream(broken) << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0\n";
  run = RunGalimo({"metric", "--gt", broken, "--est", Gt("04")}, temp);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("broken.txt:2"), std::string::npos) << run.err;
}

TEST(MetricCommand, UnequalPoseCountsAreAFailure) {
  TempDir temp;
  StatusOr<Trajectory> gt = ReadPoses(Gt("04"));
  ASSERT_TRUE(gt.ok());
  const std::string est = (temp.path() / "truncated.txt").string();
  ASSERT_TRUE(WritePoses(est, Trajectory(gt->begin(), gt->end() - 3)).ok());
  const ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--est", est, "--json"}, temp);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("271"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("268"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("truncated.txt"), std::string::npos) << run.err;
}

TEST(MetricCommand, UsageErrorsExitWith2) {
  TempDir temp;
  ProcessResult run = RunGalimo({"metric", "--gt", Gt("04"), "--gt", Gt("03"), "--est", Gt("04")}, temp);
  EXPECT_EQ(run.exit_code, 2) << run.err;
  EXPECT_NE(run.err.find("2 --gt and 1 --est"), std::string::npos) << run.err;
  run = RunGalimo({"metric", "--gt", Gt("04"), "--est", Gt("04"), "--align", "se4"}, temp);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("se4"), std::string::npos) << run.err;
  run = RunGalimo({"metric", "--est", Gt("04")}, temp);
  EXPECT_EQ(run.exit_code, 2);
}

TEST(MetricBench, ReportsTimingsAsJson) {
  TempDir temp;
  const ProcessResult run = RunGalimo({"bench", "metric", "--gt", Gt("04"), "--repeat", "3", "--json"}, temp);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json j = ParseJson(run);
  EXPECT_EQ(j["poses"], 271);
  EXPECT_EQ(j["segments"], 43);
  EXPECT_GT(j["kitti_min_ms"].get<double>(), 0.0);
  EXPECT_LE(j["kitti_min_ms"].get<double>(), j["kitti_median_ms"].get<double>());
  EXPECT_TRUE(j.contains("ape_se3_median_ms"));
  EXPECT_EQ(RunGalimo({"bench", "metric", "--gt", Gt("04"), "--repeat", "0"}, temp).exit_code, 2);
}

}  // namespace
}  // namespace galimo
