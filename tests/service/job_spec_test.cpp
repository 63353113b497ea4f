#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "coordinator/service/fitness.hpp"
#include "coordinator/service/job_spec.hpp"

namespace galimo {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

bool Mentions(const std::vector<std::string>& errors, const std::string& needle) {
  for (const std::string& e : errors) {
    if (e.find(needle) != std::string::npos) return true;
  }
  return false;
}

TEST(JobSpec, ExampleFileParsesWithEveryOption) {
  const JobSpecParse parsed =
      ParseJobSpec(ReadFile(std::string(GALIMO_SOURCE_DIR) + "/configs/jobs/example.yaml"));
  ASSERT_TRUE(parsed.errors.empty()) << parsed.errors.front();
  const JobSpec& spec = *parsed.spec;
  EXPECT_EQ(spec.name, "seq04-seq01-generational");
  EXPECT_EQ(spec.sequences, (std::vector<std::string>{"04", "01"}));
  EXPECT_EQ(spec.holdout, (std::vector<std::string>{"00"}));
  EXPECT_EQ(spec.metric, "ape_rmse");
  EXPECT_EQ(spec.fitness, FitnessKind::kInverseMeanError);
  EXPECT_EQ(spec.ga.population, 50);
  EXPECT_EQ(spec.ga.elitism, 2);
  EXPECT_EQ(spec.ga.seed, 7u);
  ASSERT_EQ(spec.ga.seed_chromosomes.size(), 2u);
  EXPECT_EQ(spec.ga.seed_chromosomes[0], StockChromosome());
  EXPECT_EQ(spec.evaluation.max_attempts, 3);
  EXPECT_DOUBLE_EQ(spec.evaluation.task_timeout_s, 1800.0);
}

// Every job file we ship parses (the paper's, the clones', the demo's, ...).
TEST(JobSpec, EveryShippedJobFileParses) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(GALIMO_SOURCE_DIR) + "/configs/jobs")) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    const JobSpecParse parsed = ParseJobSpec(ReadFile(entry.path().string()));
    EXPECT_TRUE(parsed.errors.empty()) << entry.path() << ": " << (parsed.errors.empty() ? "" : parsed.errors.front());
  }
  EXPECT_GE(files, 8);
}

TEST(JobSpec, EveryProblemIsListed) {
  const JobSpecParse parsed = ParseJobSpec(R"(
name: "bad name!"
sequences: ["04", "04"]
holdout: ["04"]
metric: rmse
fitness: best
colour: blue
ga:
  population: 1
  generations: 0
  mode: island
  selection_pressure: 3
  mutation_rate: -0.5
  elitism: 5
  decoding: legacy
  seeds: [stock, "0101"]
  speed: 11
evaluation:
  task_timeout_s: 0
  max_attempts: many
)");
  EXPECT_FALSE(parsed.spec.has_value());
  const std::vector<std::string>& e = parsed.errors;
  for (const char* needle :
       {"name: must match", "dataset: required", "sequences: has duplicates",
        "holdout: sequence 04", "metric: unknown", "fitness: unknown", "colour: unknown key",
        "ga.population", "ga.generations", "ga.mode", "ga.selection_pressure", "ga.mutation_rate",
        "ga.elitism", "ga.decoding", "ga.seeds: '0101'", "ga.speed: unknown key",
        "evaluation.task_timeout_s", "evaluation.max_attempts: expected type integer"}) {
    EXPECT_TRUE(Mentions(e, needle)) << "missing: " << needle;
  }
  EXPECT_GE(e.size(), 18u);
}

TEST(JobSpec, SyntaxErrorAndNonMapAreErrors) {
  EXPECT_FALSE(ParseJobSpec("name: [unclosed").errors.empty());
  EXPECT_FALSE(ParseJobSpec("- just\n- a list\n").errors.empty());
  EXPECT_FALSE(ParseJobSpec("").errors.empty());
}

TEST(JobSpec, MinimalFileTakesDefaults) {
  const JobSpecParse parsed = ParseJobSpec("name: a\ndataset: kitti\nsequences: ['04']\n");
  ASSERT_TRUE(parsed.spec.has_value());
  EXPECT_EQ(parsed.spec->metric, "kitti_t_err");
  EXPECT_EQ(parsed.spec->decoding, Decoding::kScaled);
  EXPECT_EQ(parsed.spec->ga.population, GaOptions{}.population);
}

TEST(Fitness, InverseMeanAndMeanInverse) {
  const std::vector<std::optional<double>> errors = {1.0, 3.0};
  EXPECT_DOUBLE_EQ(ComputeFitness(FitnessKind::kInverseMeanError, errors), 0.5);
  EXPECT_DOUBLE_EQ(ComputeFitness(FitnessKind::kMeanInverseError, errors), (1.0 + 1.0 / 3.0) / 2);
  const std::vector<std::optional<double>> failed = {1.0, std::nullopt};
  EXPECT_EQ(ComputeFitness(FitnessKind::kInverseMeanError, failed), 0.0);
  EXPECT_EQ(ComputeFitness(FitnessKind::kMeanInverseError, failed), 0.0);
  EXPECT_EQ(ComputeFitness(FitnessKind::kInverseMeanError, {}), 0.0);
  const std::vector<std::optional<double>> zero = {0.0};
  EXPECT_TRUE(std::isfinite(ComputeFitness(FitnessKind::kMeanInverseError, zero)));
}

}  // namespace
}  // namespace galimo
