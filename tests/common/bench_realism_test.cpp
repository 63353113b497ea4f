// `galimo bench realism` as a user runs it: the real executable on the real KITTI fixture (read in
// place), against itself and against a small generated sequence.

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/common/run_command.hpp"
#include "tests/common/temp_dir.hpp"

namespace galimo {
namespace {

using ::galimo::testing::Describe;
using ::galimo::testing::RunChild;
using nlohmann::json;

const std::string kFixture = std::string(GALIMO_FIXTURES_DIR) + "/kitti/seq00_first5";

// Every figure the bench promises (its --help), in its order.
const std::vector<std::string> kFigures = {
    "image.gradient_histogram_hellinger", "image.gradient_mean_dn_per_px",
    "image.power_spectrum_slope",         "image.noise_sigma_dn",
    "image.saturated_share",              "image.corners_per_cell_mean",
    "image.corners_per_cell_cv",          "image.corners_per_cell_min",
    "image.corners_per_cell_max",         "lidar.range_histogram_hellinger",
    "lidar.range_median_m",               "lidar.height_histogram_hellinger",
    "lidar.height_median_m",              "lidar.ground_height_m",
    "lidar.ground_share",                 "lidar.points_per_scan",
    "frontend.tracks_per_frame",          "frontend.share_with_depth",
    "frontend.median_track_length",       "frontend.mean_track_length"};

testing::CommandResult Galimo(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {GALIMO_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunChild(argv, 300000);
}

std::vector<std::string> Names(const json& out) {
  std::vector<std::string> names;
  for (const json& f : out["figures"]) names.push_back(f["name"].get<std::string>());
  return names;
}

TEST(BenchRealism, TheFixtureAgainstItselfDiffersByNothing) {
  const std::vector<std::string> args = {"bench", "realism", "--real", kFixture, "--generated",
                                         kFixture, "--json"};
  const testing::CommandResult r = Galimo(args);
  ASSERT_EQ(r.exit_code, 0) << Describe(args, r);
  const json out = json::parse(r.out);
  EXPECT_EQ(Names(out), kFigures);
  for (const json& f : out["figures"]) {
    if (f.contains("distance")) {
      EXPECT_EQ(f["distance"].get<double>(), 0.0) << f.dump();
    } else {
      EXPECT_EQ(f["relative_difference"].get<double>(), 0.0) << f.dump();
      EXPECT_EQ(f["real"], f["generated"]) << f.dump();
    }
  }
  EXPECT_EQ(out["real"]["frames_used"], 5);
  EXPECT_EQ(out["frontend_frames"], 5);
  // The corner grid: 4 rows of 8 cells, whose mean is the figure's.
  const json& grid = out["real"]["corners_per_cell"];
  ASSERT_EQ(grid.size(), 4u) << grid.dump();
  double sum = 0;
  for (const json& row : grid) {
    ASSERT_EQ(row.size(), 8u) << grid.dump();
    for (const json& cell : row) sum += cell.get<double>();
  }
  EXPECT_EQ(grid, out["generated"]["corners_per_cell"]);
  for (const json& f : out["figures"]) {
    if (f["name"] == "image.corners_per_cell_mean") EXPECT_NEAR(f["real"].get<double>(), sum / 32, 1e-9);
  }
  // The fixture holds 5 frames, not the 16 the issue asked for, and the bench says so.
  ASSERT_GE(out["notes"].size(), 2u);
  EXPECT_NE(out["notes"][0].get<std::string>().find("16"), std::string::npos) << out["notes"].dump();
}

TEST(BenchRealism, AGeneratedSequenceGivesEveryFigureOnBothSides) {
  const testing::TempDir dir;
  const std::string root = (dir.path() / "synth").string();
  const std::vector<std::string> synth = {"synth", "--scenario", "suburban", "--frames", "7",
                                          "--out", root};
  const testing::CommandResult s = Galimo(synth);
  ASSERT_EQ(s.exit_code, 0) << Describe(synth, s);

  const std::vector<std::string> args = {"bench", "realism", "--generated", root, "--json"};
  const testing::CommandResult r = Galimo(args);
  ASSERT_EQ(r.exit_code, 0) << Describe(args, r);
  const json out = json::parse(r.out);
  EXPECT_EQ(Names(out), kFigures);
  EXPECT_EQ(out["generated"]["frames_used"], 7);
  EXPECT_EQ(out["frontend_frames"], 5);  // the fixture's length
  for (const json& f : out["figures"]) {
    if (f.contains("distance")) {
      EXPECT_GT(f["distance"].get<double>(), 0.0) << f.dump();
      EXPECT_LE(f["distance"].get<double>(), 1.0) << f.dump();
    } else {
      EXPECT_TRUE(f["real"].is_number()) << f.dump();
      EXPECT_TRUE(f["generated"].is_number()) << f.dump();
    }
  }

  // The table names every figure too; --frames takes the first frames of each dataset, and the
  // frontend the shorter of both.
  const testing::CommandResult table = Galimo({"bench", "realism", "--generated", root, "--frames", "2"});
  ASSERT_EQ(table.exit_code, 0) << table.err;
  for (const std::string& name : kFigures) EXPECT_NE(table.out.find(name), std::string::npos) << name;
  EXPECT_NE(table.out.find("sequence 00: 2 of 7 frames"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("the first 2 frames of each dataset"), std::string::npos) << table.out;
}

TEST(BenchRealism, ADatasetThatDoesNotOpenIsNamed) {
  const std::vector<std::string> args = {"bench", "realism", "--generated", "/nonexistent/synth"};
  const testing::CommandResult r = Galimo(args);
  EXPECT_EQ(r.exit_code, 1) << Describe(args, r);
  EXPECT_NE(r.err.find("/nonexistent/synth"), std::string::npos) << r.err;
}

TEST(BenchRealism, UsageErrorsExitTwo) {
  EXPECT_EQ(Galimo({"bench", "realism"}).exit_code, 2);  // --generated is required
  EXPECT_EQ(Galimo({"bench", "realism", "--generated", kFixture, "--frames", "-1"}).exit_code, 2);
}

}  // namespace
}  // namespace galimo
