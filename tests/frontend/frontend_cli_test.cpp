// `galimo frontend` as a process: JSON statistics, the cache on the second run, the CSV dump.

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/frontend/test_util.hpp"

namespace galimo {
namespace {

using testing::FixtureRoot;
using testing::TempDir;

std::string RunGalimo(const std::string& arguments, int* exit_code) {
  const std::string command = std::string(GALIMO_BINARY) + " " + arguments + " 2>&1";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  std::string output;
  char buffer[4096];
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) output += buffer;
  *exit_code = WEXITSTATUS(::pclose(pipe));
  return output;
}

TEST(FrontendCommand, BuildsThenLoadsTheCacheAndDumpsCsv) {
  TempDir dir("cli");
  const std::string base = "frontend --dataset " + FixtureRoot() + " --sequence 00 --cache-dir " +
                           (dir.path() / "cache").string() + " --json";
  int code = -1;
  const std::string first = RunGalimo(base + " --dump-csv " + (dir.path() / "obs.csv").string(), &code);
  ASSERT_EQ(code, 0) << first;
  const nlohmann::json a = nlohmann::json::parse(first);
  EXPECT_EQ(a["frames"], 5);
  EXPECT_FALSE(a["from_cache"].get<bool>());
  EXPECT_GE(a["tracks_per_frame"]["min"].get<int>(), 1000);
  const std::string second = RunGalimo(base, &code);
  ASSERT_EQ(code, 0) << second;
  const nlohmann::json b = nlohmann::json::parse(second);
  EXPECT_TRUE(b["from_cache"].get<bool>());
  EXPECT_EQ(a["observations"], b["observations"]);
  EXPECT_EQ(a["share_depth"], b["share_depth"]);

  std::ifstream csv(dir.path() / "obs.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "frame,track_id,u,v,depth_m,depth_kind,label");
  long rows = 0, empty_depth = 0;
  while (std::getline(csv, line)) {
    ++rows;
    if (line.find(",,none,") != std::string::npos) ++empty_depth;
  }
  EXPECT_EQ(rows, a["observations"].get<long>());
  EXPECT_GT(empty_depth, 0);
  EXPECT_LT(empty_depth, rows);
}

TEST(FrontendCommand, MissingDatasetFailsWithExitCode1AndUsageWith2) {
  int code = -1;
  const std::string out = RunGalimo("frontend --dataset /nonexistent --sequence 00 --json", &code);
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("galimo frontend: error"), std::string::npos) << out;
  RunGalimo("frontend --sequence 00", &code);
  EXPECT_EQ(code, 2);
}

TEST(FrontendBench, ReportsSpeedCacheLoadAndMemory) {
  int code = -1;
  const std::string out = RunGalimo("bench frontend --dataset " + FixtureRoot() +
                                        " --sequence 00 --frames 6 --cache-frames 20 --cache-tracks 300 --json",
                                    &code);
  ASSERT_EQ(code, 0) << out;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["pipeline"]["frames"], 6);
  EXPECT_GT(j["pipeline"]["frames_per_second"].get<double>(), 0.0);
  EXPECT_GT(j["pipeline"]["tracks_per_frame"].get<double>(), 500.0);
  EXPECT_EQ(j["cache"]["frames"], 20);
  EXPECT_GT(j["cache"]["megabytes"].get<double>(), 20 * 300 * 22 / 1e6);
  EXPECT_GT(j["peak_rss_mb"].get<double>(), 1.0);
  EXPECT_EQ(j["opencv_threads"], 1);
  RunGalimo("bench frontend --frames 0", &code);
  EXPECT_EQ(code, 2);
}

}  // namespace
}  // namespace galimo
