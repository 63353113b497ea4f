// GaState: save / restore mid-run gives the continuation of an uninterrupted run (in memory and
// through the text form), the text form round-trips exactly, and bad text or inconsistent states
// are rejected with a message naming the field.

#include <gtest/gtest.h>

#include <cmath>

#include "coordinator/ga/ga_engine.hpp"
#include "tests/ga/ga_test_util.hpp"

namespace galimo {
namespace {

using testing::EvaluateAll;
using testing::RunToEnd;

double Target(const Chromosome& c) { return testing::TargetFitness(c, testing::ExampleTarget()); }

GaOptions SmallRun(GaMode mode) {
  GaOptions options;
  options.mode = mode;
  options.population = 12;
  options.generations = 9;
  options.elitism = 2;
  options.pairs_per_iteration = 3;
  options.seed = 31;
  options.seed_chromosomes = {EncodeNearest(LimoParams{})};
  return options;
}

void Step(GaEngine* engine, int generations) {
  for (int g = 0; g < generations && !engine->done(); ++g) {
    engine->Tell(EvaluateAll(engine->pending(), Target));
  }
}

class SaveRestore : public ::testing::TestWithParam<GaMode> {};

TEST_P(SaveRestore, RestoredRunContinuesIdentically) {
  const GaOptions options = SmallRun(GetParam());
  GaEngine uninterrupted(options);
  RunToEnd(&uninterrupted, Target);
  for (int stop = 0; stop <= options.generations; ++stop) {
    GaEngine first(options);
    Step(&first, stop);
    ASSERT_TRUE(CheckGaState(options, first.state()).ok())
        << CheckGaState(options, first.state()).message();
    GaEngine in_memory = GaEngine::Restore(options, first.state());
    const StatusOr<GaState> parsed = ParseGaState(SerializeGaState(first.state()));
    ASSERT_TRUE(parsed.ok()) << parsed.message();
    ASSERT_EQ(*parsed, first.state());
    GaEngine from_text = GaEngine::Restore(options, *parsed);
    RunToEnd(&in_memory, Target);
    RunToEnd(&from_text, Target);
    EXPECT_EQ(in_memory.state(), uninterrupted.state()) << "stopped after " << stop;
    EXPECT_EQ(from_text.state(), uninterrupted.state()) << "stopped after " << stop;
  }
}

INSTANTIATE_TEST_SUITE_P(BothModes, SaveRestore,
                         ::testing::Values(GaMode::kGenerational, GaMode::kSteadyState));

TEST(GaStateText, RoundTripsAwkwardDoublesBitForBit) {
  GaState state;
  state.generation = 1;
  state.rng = {0x0123456789abcdefULL, 0xffffffffffffffffULL, 0, 42};
  const double values[] = {0.1 + 0.2, 1.0 / 3.0, 5e-324, 1.7976931348623157e308, 0.0, 123456.789};
  Rng rng(1);
  for (double v : values) state.population.push_back({Chromosome::FromGenes({std::uint32_t(rng.NextU64() & 2047u)}), v});
  state.pending = {EncodeNearest(LimoParams{})};
  state.history.push_back({0, 1.0 / 3.0, 0.1 + 0.2, state.population[1].chromosome});
  const std::string text = SerializeGaState(state);
  const StatusOr<GaState> parsed = ParseGaState(text);
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  EXPECT_EQ(*parsed, state);
  for (std::size_t i = 0; i < state.population.size(); ++i) {
    EXPECT_EQ(std::signbit(parsed->population[i].fitness), std::signbit(values[i]));
  }
  EXPECT_EQ(SerializeGaState(*parsed), text);
}

TEST(GaStateText, EmptyStateRoundTrips) {
  const GaState state;
  const StatusOr<GaState> parsed = ParseGaState(SerializeGaState(state));
  ASSERT_TRUE(parsed.ok()) << parsed.message();
  EXPECT_EQ(*parsed, state);
}

// Replaces the first occurrence of `from` in the serialised text and expects a parse error
// whose message contains `field`.
void ExpectParseError(const std::string& text, const std::string& from, const std::string& to,
                      const std::string& field) {
  std::string bad = text;
  const std::size_t at = bad.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  bad.replace(at, from.size(), to);
  const StatusOr<GaState> parsed = ParseGaState(bad);
  ASSERT_FALSE(parsed.ok()) << "accepted text with '" << to << "'";
  EXPECT_NE(parsed.message().find(field), std::string::npos)
      << "message '" << parsed.message() << "' should name " << field;
}

TEST(GaStateText, ParseErrorsNameTheField) {
  GaOptions options = SmallRun(GaMode::kGenerational);
  GaEngine engine(options);
  Step(&engine, 2);
  GaState state = engine.state();
  state.population[2].fitness = 0.625;  // a recognisable token to spoil
  state.pending[1] = Chromosome::FromGenes({1234, 5, 6, 7, 8});
  const std::string text = SerializeGaState(state);
  const std::string pending1 = state.pending[1].ToString();
  ExpectParseError(text, "galimo_ga_state 1", "galimo_ga_state 2", "(format)");
  ExpectParseError(text, "generation 2", "generation two", "(generation)");
  ExpectParseError(text, "rng ", "rng zz", "(rng[0])");
  ExpectParseError(text, " 0.625\n", " abc\n", "(population[2].fitness)");
  ExpectParseError(text, " 0.625\n", " -0.5\n", "(population[2].fitness)");
  ExpectParseError(text, " 0.625\n", " nan\n", "(population[2].fitness)");
  ExpectParseError(text, pending1, pending1.substr(0, 10) + "2" + pending1.substr(11),
                   "(pending[1])");
  ExpectParseError(text, "population 12", "population 13", "(population[12].chromosome)");
  ExpectParseError(text, "history 2", "history x", "(history)");
  ExpectParseError(text, "history 2", "history 3", "(history[2])");
  ExpectParseError(text + "junk\n", "junk", "junk", "(end)");
  const StatusOr<GaState> cut = ParseGaState(text.substr(0, text.size() / 2));
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.message().find("line "), std::string::npos) << cut.message();
}

TEST(CheckGaState, RejectsStatesThatDoNotFitTheOptions) {
  const GaOptions options = SmallRun(GaMode::kGenerational);
  GaEngine engine(options);
  EXPECT_TRUE(CheckGaState(options, engine.state()).ok());  // fresh: generation 0
  Step(&engine, 3);
  ASSERT_TRUE(CheckGaState(options, engine.state()).ok());

  GaState state = engine.state();
  state.pending.pop_back();
  EXPECT_NE(CheckGaState(options, state).message().find("pending"), std::string::npos);
  state = engine.state();
  state.population.pop_back();
  EXPECT_NE(CheckGaState(options, state).message().find("population"), std::string::npos);
  state = engine.state();
  state.history.pop_back();
  EXPECT_NE(CheckGaState(options, state).message().find("history"), std::string::npos);
  state = engine.state();
  state.population[4].fitness = -1.0;
  EXPECT_NE(CheckGaState(options, state).message().find("population[4].fitness"),
            std::string::npos);
  state = engine.state();
  state.generation = options.generations + 1;
  EXPECT_NE(CheckGaState(options, state).message().find("generation"), std::string::npos);
  GaOptions steady = options;
  steady.mode = GaMode::kSteadyState;  // 2 K = 6 pending, not population - elitism = 10
  EXPECT_NE(CheckGaState(steady, engine.state()).message().find("pending"), std::string::npos);
}

TEST(GaState, DoneRunHasNoPendingAndGenerationEqualsGenerations) {
  const GaOptions options = SmallRun(GaMode::kSteadyState);
  GaEngine engine(options);
  RunToEnd(&engine, Target);
  EXPECT_TRUE(engine.done());
  EXPECT_EQ(engine.generation(), options.generations);
  EXPECT_EQ(engine.history().size(), std::size_t(options.generations));
  EXPECT_TRUE(CheckGaState(options, engine.state()).ok());
}

}  // namespace
}  // namespace galimo
