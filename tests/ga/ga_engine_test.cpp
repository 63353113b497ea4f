// GaEngine: options, generation 0, selection / crossover / mutation measured through the engine,
// elitism, steady state, fixed-seed golden runs, convergence. Statistical tolerances are 4
// standard deviations of the binomial count they bound; seeds are fixed, so results reproduce.

#include "coordinator/ga/ga_engine.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <functional>
#include <set>
#include <string>

#include "tests/ga/ga_test_util.hpp"

namespace galimo {
namespace {

using testing::BinomialTolerance;
using testing::EvaluateAll;
using testing::RunToEnd;
using testing::TargetFitness;

Chromosome Bits(const std::string& text) { return *Chromosome::Parse(text); }

// Distinct chromosomes: gene 0 = i, the rest zero.
std::vector<Chromosome> Numbered(int count) {
  std::vector<Chromosome> chromosomes;
  for (int i = 0; i < count; ++i) chromosomes.push_back(Chromosome::FromGenes({std::uint32_t(i)}));
  return chromosomes;
}

double Target(const Chromosome& c) { return TargetFitness(c, testing::ExampleTarget()); }

// ------------------------------------------------------------------------------------------
// Options.

TEST(GaOptions, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(GaOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(GaOptions{}.IsValid(nullptr));
}

TEST(GaOptions, IsValidNamesTheBadField) {
  struct Case {
    std::string field;
    std::function<void(GaOptions&)> spoil;
  };
  const std::vector<Case> cases = {
      {"population", [](GaOptions& o) { o.population = 1; o.elitism = 0; }},
      {"generations", [](GaOptions& o) { o.generations = 0; }},
      {"selection_pressure", [](GaOptions& o) { o.selection_pressure = 2.5; }},
      {"selection_pressure", [](GaOptions& o) { o.selection_pressure = 0.99; }},
      {"selection_pressure", [](GaOptions& o) { o.selection_pressure = std::nan(""); }},
      {"crossover_rate", [](GaOptions& o) { o.crossover_rate = 1.01; }},
      {"mutation_rate", [](GaOptions& o) { o.mutation_rate = -0.1; }},
      {"elitism", [](GaOptions& o) { o.elitism = -1; }},
      {"elitism", [](GaOptions& o) { o.elitism = o.population; }},
      {"pairs_per_iteration", [](GaOptions& o) { o.pairs_per_iteration = 0; }},
      {"seed_chromosomes", [](GaOptions& o) { o.population = 3; o.seed_chromosomes = Numbered(4); }},
  };
  for (const Case& c : cases) {
    GaOptions options;
    c.spoil(options);
    std::string why;
    EXPECT_FALSE(options.IsValid(&why)) << c.field;
    EXPECT_EQ(why.rfind(c.field, 0), 0u) << "message '" << why << "' should start with " << c.field;
  }
}

TEST(GaMode, TextRoundTripAndUnknownModeIsAnError) {
  for (GaMode mode : {GaMode::kGenerational, GaMode::kSteadyState}) {
    const auto parsed = ParseGaMode(ToString(mode));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, mode);
  }
  const auto bad = ParseGaMode("steady");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("steady_state"), std::string::npos);
}

// ------------------------------------------------------------------------------------------
// Linear ranking.

TEST(RankingProbabilities, MatchesTheFormulaWithTiesRankedByIndex) {
  // Fitness 3, 1, 4, 1, 5: ascending by (fitness, index) = 1 (r0), 3 (r1), 0 (r2), 2 (r3), 4 (r4).
  const std::vector<double> fitness = {3, 1, 4, 1, 5};
  const std::vector<double> p = RankingProbabilities(fitness, 1.5);
  const int rank[] = {2, 0, 3, 1, 4};
  double sum = 0.0;
  for (int i = 0; i < 5; ++i) {
    EXPECT_DOUBLE_EQ(p[i], (2.0 - 1.5 + 2.0 * 0.5 * rank[i] / 4.0) / 5.0) << "slot " << i;
    sum += p[i];
  }
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(p[1], 0.1);  // worst: (2 - SP) / N
  EXPECT_DOUBLE_EQ(p[4], 0.3);  // best: SP / N
}

TEST(RankingProbabilities, PressureOneIsUniformAndTwoStarvesTheWorst) {
  const std::vector<double> fitness = {0.2, 0.9, 0.5, 0.1};
  for (double p : RankingProbabilities(fitness, 1.0)) EXPECT_DOUBLE_EQ(p, 0.25);
  const std::vector<double> p = RankingProbabilities(fitness, 2.0);
  EXPECT_EQ(p[3], 0.0);
  EXPECT_DOUBLE_EQ(p[1], 0.5);
}

// Generational selection, observed through the engine: with crossover and mutation off every
// child is a copy of a parent drawn by roulette over the ranking probabilities. 20000 engines
// (different seeds) x 10 children = 200000 draws from a population with tied fitness values.
TEST(GenerationalSelection, ParentFrequenciesMatchLinearRanking) {
  const std::vector<double> fitness = {3, 1, 4, 1, 5, 9, 2, 6, 5, 3};
  const int n = int(fitness.size());
  GaOptions options;
  options.population = n;
  options.generations = 2;
  options.elitism = 0;
  options.crossover_rate = 0.0;
  options.mutation_rate = 0.0;
  options.selection_pressure = 1.8;
  options.seed_chromosomes = Numbered(n);
  std::vector<double> counts(n, 0.0);
  double draws = 0;
  for (std::uint64_t seed = 1; seed <= 20000; ++seed) {
    options.seed = seed;
    GaEngine engine(options);
    engine.Tell(fitness);
    for (const Chromosome& child : engine.pending()) {
      const std::uint32_t parent = child.gene(0);
      ASSERT_TRUE(parent < std::uint32_t(n) && child == options.seed_chromosomes[parent])
          << "child is not a copy of a member: " << child.ToString();
      counts[parent] += 1;
      draws += 1;
    }
  }
  // Expected: the formula with ranks computed here independently (ascending, ties by index).
  for (int i = 0; i < n; ++i) {
    int rank = 0;
    for (int j = 0; j < n; ++j) rank += fitness[j] < fitness[i] || (fitness[j] == fitness[i] && j < i);
    const double p = (2.0 - 1.8 + 2.0 * 0.8 * rank / (n - 1)) / n;
    EXPECT_NEAR(counts[i], draws * p, BinomialTolerance(draws, p)) << "slot " << i;
  }
}

// ------------------------------------------------------------------------------------------
// Generation 0, crossover and mutation through the engine.

TEST(Generation0, SeedChromosomesComeFirstThenRandom) {
  GaOptions options;
  options.population = 6;
  options.seed_chromosomes = {EncodeNearest(LimoParams{}), Bits(std::string(55, '1'))};
  const GaEngine engine(options);
  ASSERT_EQ(engine.pending().size(), 6u);
  EXPECT_EQ(engine.pending()[0], options.seed_chromosomes[0]);
  EXPECT_EQ(engine.pending()[1], options.seed_chromosomes[1]);
  const std::set<Chromosome> distinct(engine.pending().begin(), engine.pending().end());
  EXPECT_EQ(distinct.size(), 6u);  // the random rest differs from the seeds and each other
  EXPECT_EQ(engine.generation(), 0);
  EXPECT_TRUE(engine.population().empty());
  EXPECT_TRUE(engine.history().empty());
}

TEST(Generation0, RandomBitsAreFairCoins) {
  GaOptions options;
  options.population = 400;
  const GaEngine engine(options);
  int ones = 0;
  for (const Chromosome& c : engine.pending()) ones += std::popcount(c.word());
  const double bits = 400.0 * Chromosome::kNumBits;
  EXPECT_NEAR(ones, bits / 2, BinomialTolerance(bits, 0.5));
}

TEST(GenerationalMutation, MeasuredRateMatchesMutationRate) {
  for (const double rate : {0.1, 0.02}) {
    GaOptions options;
    options.population = 50;
    options.generations = 2;
    options.mutation_rate = rate;
    options.seed_chromosomes.assign(50, Chromosome());  // all zeros: every 1 in a child is a flip
    double flips = 0, bits = 0;
    for (std::uint64_t seed = 1; seed <= 100; ++seed) {
      options.seed = seed;
      GaEngine engine(options);
      engine.Tell(std::vector<double>(50, 1.0));
      for (const Chromosome& c : engine.pending()) flips += std::popcount(c.word());
      bits += double(engine.pending().size()) * Chromosome::kNumBits;
    }
    EXPECT_NEAR(flips, bits * rate, BinomialTolerance(bits, rate)) << "rate " << rate;
  }
}

// Children in pairs (2j, 2j + 1) come from two members a, b: where a and b agree both children
// carry that bit, where they differ each child carries one of them.
bool IsChildPairOf(const Chromosome& c1, const Chromosome& c2, const std::vector<Individual>& pop) {
  for (const Individual& a : pop) {
    for (const Individual& b : pop) {
      const std::uint64_t x = a.chromosome.word(), y = b.chromosome.word();
      if ((c1.word() & c2.word()) == (x & y) && (c1.word() | c2.word()) == (x | y)) return true;
    }
  }
  return false;
}

TEST(GenerationalCrossover, EveryChildBitComesFromItsParentsWithoutMutation) {
  GaOptions options;
  options.population = 11;
  options.elitism = 1;  // 10 children = 5 complete pairs
  options.generations = 6;
  options.mutation_rate = 0.0;
  GaEngine engine(options);
  engine.Tell(EvaluateAll(engine.pending(), Target));
  int novel_children = 0;
  while (!engine.done()) {
    const std::vector<Chromosome> children = engine.pending();
    for (std::size_t j = 0; j + 1 < children.size(); j += 2) {
      EXPECT_TRUE(IsChildPairOf(children[j], children[j + 1], engine.population()))
          << "generation " << engine.generation() << " pair " << j / 2;
    }
    for (const Chromosome& c : children) {
      novel_children += std::none_of(engine.population().begin(), engine.population().end(),
                                     [&](const Individual& m) { return m.chromosome == c; });
    }
    engine.Tell(EvaluateAll(children, Target));
  }
  EXPECT_GT(novel_children, 0);  // crossover did mix (not only copies)
}

TEST(GenerationalCrossover, RateZeroCopiesParents) {
  GaOptions options;
  options.population = 12;
  options.generations = 5;
  options.crossover_rate = 0.0;
  options.mutation_rate = 0.0;
  GaEngine engine(options);
  engine.Tell(EvaluateAll(engine.pending(), Target));
  while (!engine.done()) {
    for (const Chromosome& c : engine.pending()) {
      EXPECT_TRUE(std::any_of(engine.population().begin(), engine.population().end(),
                              [&](const Individual& m) { return m.chromosome == c; }));
    }
    engine.Tell(EvaluateAll(engine.pending(), Target));
  }
}

// Population {all zeros, all ones}, SP = 1 (parents differ with probability 1/2), no mutation:
// a pair is mixed exactly when it was recombined and its parents differ, P = rate / 2 (up to the
// 2^-54 chance that a uniform crossover returns a parent).
TEST(GenerationalCrossover, PairsAreRecombinedWithCrossoverRate) {
  GaOptions options;
  options.population = 2;
  options.elitism = 0;
  options.generations = 2;
  options.selection_pressure = 1.0;
  options.crossover_rate = 0.3;
  options.mutation_rate = 0.0;
  options.seed_chromosomes = {Chromosome(), Bits(std::string(55, '1'))};
  constexpr int kPairs = 20000;
  int mixed = 0;
  for (int seed = 1; seed <= kPairs; ++seed) {
    options.seed = std::uint64_t(seed);
    GaEngine engine(options);
    engine.Tell(std::vector<double>{1.0, 2.0});
    const std::uint64_t w = engine.pending()[0].word();
    mixed += w != 0 && w != options.seed_chromosomes[1].word();
  }
  EXPECT_NEAR(mixed, kPairs * 0.15, BinomialTolerance(kPairs, 0.15));
}

// ------------------------------------------------------------------------------------------
// Elitism and fitness bookkeeping.

TEST(GenerationalElitism, ElitesAreCarriedWithTheirFitnessAndBestNeverDecreases) {
  for (const int elitism : {1, 3}) {
    GaOptions options;
    options.population = 10;
    options.generations = 15;
    options.elitism = elitism;
    options.mutation_rate = 0.2;
    GaEngine engine(options);
    engine.Tell(EvaluateAll(engine.pending(), Target));
    while (!engine.done()) {
      ASSERT_EQ(engine.pending().size(), std::size_t(10 - elitism));  // elites are not re-asked
      std::vector<Individual> previous = engine.population();
      std::stable_sort(previous.begin(), previous.end(),
                       [](const Individual& a, const Individual& b) { return a.fitness > b.fitness; });
      engine.Tell(EvaluateAll(engine.pending(), Target));
      for (int e = 0; e < elitism; ++e) EXPECT_EQ(engine.population()[e], previous[e]);
      const auto& h = engine.history();
      EXPECT_GE(h.back().best_fitness, h[h.size() - 2].best_fitness);
    }
    // Every carried or told fitness is the true fitness of its chromosome.
    for (const Individual& m : engine.population()) EXPECT_EQ(m.fitness, Target(m.chromosome));
  }
}

TEST(GaEngine, HistorySummarisesEachGenerationAndBestIsTheLowestIndexAmongTies) {
  GaOptions options;
  options.population = 4;
  options.generations = 2;
  GaEngine engine(options);
  engine.Tell(std::vector<double>{1.0, 4.0, 2.0, 4.0});
  ASSERT_EQ(engine.history().size(), 1u);
  const GenerationSummary& s = engine.history()[0];
  EXPECT_EQ(s.generation, 0);
  EXPECT_EQ(s.best_fitness, 4.0);
  EXPECT_EQ(s.mean_fitness, 2.75);
  EXPECT_EQ(s.best_chromosome, engine.population()[1].chromosome);
  EXPECT_EQ(engine.best().chromosome, engine.population()[1].chromosome);
  EXPECT_EQ(engine.generation(), 1);
}

TEST(GaEngine, FailedEvaluationsCountAsZeroFitness) {
  GaOptions options;
  options.population = 4;
  options.generations = 1;
  GaEngine engine(options);
  engine.Tell(std::vector<double>{std::nan(""), -3.0, INFINITY, 0.5});
  ASSERT_TRUE(engine.done());
  EXPECT_EQ(engine.generation(), 1);
  const double expected[] = {0.0, 0.0, 0.0, 0.5};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(engine.population()[i].fitness, expected[i]);
  EXPECT_EQ(engine.history()[0].mean_fitness, 0.125);
}

TEST(GaEngineDeathTest, TellWithTheWrongCountAborts) {
  GaOptions options;
  options.population = 4;
  GaEngine engine(options);
  EXPECT_DEATH(engine.Tell(std::vector<double>{1.0, 2.0}), "");
}

// ------------------------------------------------------------------------------------------
// Steady state.

GaOptions SteadyOptions() {
  GaOptions options;
  options.mode = GaMode::kSteadyState;
  options.population = 20;
  options.generations = 12;
  options.pairs_per_iteration = 5;
  return options;
}

TEST(SteadyState, EvaluationCountIsPopulationPlusTwoKPerIteration) {
  GaOptions options = SteadyOptions();
  GaEngine engine(options);
  EXPECT_EQ(RunToEnd(&engine, Target), 20 + 11 * 2 * 5);
  // The seed's configuration: 50 + 50 x 5 x 2 = 550 (docs/design.md, "GA"), with G = 51.
  options.population = 50;
  options.generations = 51;
  GaEngine seed_like(options);
  EXPECT_EQ(RunToEnd(&seed_like, Target), 550);
  EXPECT_EQ(seed_like.history().size(), 51u);
}

TEST(SteadyState, ChildReplacesTheCurrentWorstOnlyWhenStrictlyBetter) {
  GaOptions options = SteadyOptions();
  options.population = 4;
  options.pairs_per_iteration = 3;
  GaEngine engine(options);
  engine.Tell(std::vector<double>{1.0, 2.0, 2.0, 3.0});
  const std::vector<Individual> before = engine.population();
  const std::vector<Chromosome> children = engine.pending();
  ASSERT_EQ(children.size(), 6u);
  engine.Tell(std::vector<double>{0.5, 1.0, 2.0, 2.5, 5.0, 2.0});
  // 0.5 < 1 and 1 == 1: dropped. 2 > 1: replaces slot 0 -> {2, 2, 2, 3}. 2.5 > 2: replaces the
  // worst with the lowest index, slot 0 -> {2.5, 2, 2, 3}. 5 > 2: replaces slot 1 ->
  // {2.5, 5, 2, 3}. 2 == 2: dropped.
  const std::vector<Individual> expected = {
      {children[3], 2.5}, {children[4], 5.0}, before[2], before[3]};
  EXPECT_EQ(engine.population(), expected);
}

TEST(SteadyState, BestAndWorstNeverDecrease) {
  GaOptions options = SteadyOptions();
  GaEngine engine(options);
  engine.Tell(EvaluateAll(engine.pending(), Target));
  while (!engine.done()) {
    const auto [lo, hi] = std::minmax_element(
        engine.population().begin(), engine.population().end(),
        [](const Individual& a, const Individual& b) { return a.fitness < b.fitness; });
    const double worst = lo->fitness, best = hi->fitness;
    engine.Tell(EvaluateAll(engine.pending(), Target));
    for (const Individual& m : engine.population()) EXPECT_GE(m.fitness, worst);
    EXPECT_GE(engine.history().back().best_fitness, best);
  }
}

// With crossover and mutation off the children of a pair are copies of its parents: they must be
// two different members (the mate is drawn among the others), and the first parent follows the
// ranking formula.
TEST(SteadyState, MateIsAnotherMemberAndFirstParentFollowsRanking) {
  GaOptions options = SteadyOptions();
  options.population = 6;
  options.generations = 2;
  options.pairs_per_iteration = 5;
  options.crossover_rate = 0.0;
  options.mutation_rate = 0.0;
  options.seed_chromosomes = Numbered(6);
  const std::vector<double> fitness = {0.1, 0.6, 0.3, 0.5, 0.2, 0.4};  // ranks 0 5 2 4 1 3
  std::vector<double> first_counts(6, 0.0);
  double pairs = 0;
  for (std::uint64_t seed = 1; seed <= 8000; ++seed) {
    options.seed = seed;
    GaEngine engine(options);
    engine.Tell(fitness);
    for (std::size_t j = 0; j < engine.pending().size(); j += 2) {
      // Both children are copies of members (no random parents were needed) and differ.
      for (std::size_t k = j; k <= j + 1; ++k) {
        const Chromosome& child = engine.pending()[k];
        ASSERT_TRUE(child.gene(0) < 6 && child == Chromosome::FromGenes({child.gene(0)}))
            << "child " << k << " is not a member: " << child.ToString();
      }
      ASSERT_NE(engine.pending()[j], engine.pending()[j + 1]);
      first_counts[engine.pending()[j].gene(0)] += 1;
      pairs += 1;
    }
  }
  const int rank[] = {0, 5, 2, 4, 1, 3};
  for (int i = 0; i < 6; ++i) {
    const double p = (2.0 - 1.5 + 2.0 * 0.5 * rank[i] / 5.0) / 6.0;
    EXPECT_NEAR(first_counts[i], pairs * p, BinomialTolerance(pairs, p)) << "slot " << i;
  }
}

// A population of one repeated chromosome: every pair has identical parents, so both are
// replaced by random chromosomes (allow_random_parent); the children are then not copies.
TEST(SteadyState, IdenticalParentsAreReplacedByRandomOnes) {
  GaOptions options = SteadyOptions();
  options.population = 8;
  options.generations = 2;
  options.mutation_rate = 0.0;
  options.crossover_rate = 0.0;
  const Chromosome same = EncodeNearest(LimoParams{});
  options.seed_chromosomes.assign(8, same);
  GaEngine engine(options);
  engine.Tell(std::vector<double>(8, 1.0));
  int ones = 0;
  for (const Chromosome& child : engine.pending()) {
    EXPECT_NE(child, same);
    ones += std::popcount(child.word());
  }
  const double bits = double(engine.pending().size()) * Chromosome::kNumBits;
  EXPECT_NEAR(ones, bits / 2, BinomialTolerance(bits, 0.5));
}

// ------------------------------------------------------------------------------------------
// Determinism, golden runs, convergence.

TEST(GaEngine, SameSeedGivesIdenticalRunsAndOtherSeedsDiffer) {
  for (GaMode mode : {GaMode::kGenerational, GaMode::kSteadyState}) {
    GaOptions options;
    options.mode = mode;
    options.population = 16;
    options.generations = 10;
    options.seed = 99;
    GaEngine a(options), b(options);
    RunToEnd(&a, Target);
    RunToEnd(&b, Target);
    EXPECT_EQ(a.state(), b.state());
    options.seed = 100;
    GaEngine c(options);
    RunToEnd(&c, Target);
    EXPECT_NE(a.state().population, c.state().population);
  }
}

struct Golden {
  std::string best_chromosome;
  std::vector<double> best_fitness;  // per generation
  std::vector<double> mean_fitness;
};

void ExpectGolden(const GaOptions& options, const Golden& golden) {
  GaEngine engine(options);
  RunToEnd(&engine, Target);
  ASSERT_EQ(engine.history().size(), golden.best_fitness.size());
  for (std::size_t g = 0; g < golden.best_fitness.size(); ++g) {
    const GenerationSummary& s = engine.history()[g];
    EXPECT_EQ(s.generation, int(g));
    EXPECT_NEAR(s.best_fitness, golden.best_fitness[g], 1e-12) << "generation " << g;
    EXPECT_NEAR(s.mean_fitness, golden.mean_fitness[g], 1e-12) << "generation " << g;
  }
  EXPECT_EQ(engine.best().chromosome.ToString(), golden.best_chromosome);
  EXPECT_EQ(engine.history().back().best_chromosome.ToString(), golden.best_chromosome);
}

// Golden runs: values observed from this implementation (seed 2024, fitness Target) and pinned,
// so any change of the draw order, an operator or the bookkeeping shows up here.
TEST(GoldenRun, Generational) {
  GaOptions options;
  options.population = 8;
  options.generations = 6;
  options.elitism = 1;
  options.seed = 2024;
  options.seed_chromosomes = {EncodeNearest(LimoParams{})};
  ExpectGolden(options,
               {"0010000111010111011100001101111010111111010110000111100",
                {0.55934421155698522, 0.57386934829380565, 0.61364958156676952,
                 0.7027620860089141, 0.71073894540253812, 0.71073894540253812},
                {0.52653483847525018, 0.534096029989236, 0.56035525352659332,
                 0.58872985447765869, 0.61909808280636125, 0.62643430145119416}});
}

TEST(GoldenRun, SteadyState) {
  GaOptions options;
  options.mode = GaMode::kSteadyState;
  options.population = 8;
  options.generations = 6;
  options.pairs_per_iteration = 2;
  options.seed = 2024;
  ExpectGolden(options,
               {"0010110111010101011110000100010000111100001001111000010",
                {0.6004349442966509, 0.6004349442966509, 0.64216962135538802,
                 0.69929752878136764, 0.69929752878136764, 0.69929752878136764},
                {0.53688199308034856, 0.54048169577563998, 0.57431844150759392,
                 0.61616357447684555, 0.62517419822949327, 0.65195098341375002}});
}

// Convergence on fitness = 1 / (1 + normalised distance of Decode(c) to a target): over five
// seeds the best found must lie near the target (mean distance < 0.05, i.e. about 5 % of each
// range; the binary code's Hamming cliffs make exact hits rare) and at most half as far as the
// best of the same number of uniformly random chromosomes (random search: about 0.12-0.16).
double MeanBestDistance(GaOptions options, double* random_search_distance) {
  double ga_sum = 0.0, random_sum = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    options.seed = seed;
    GaEngine engine(options);
    const int evaluations = RunToEnd(&engine, Target);
    ga_sum += testing::NormalisedDistance(Decode(engine.best().chromosome), testing::ExampleTarget());
    GaOptions random_options;
    random_options.population = evaluations;
    random_options.generations = 1;
    random_options.seed = seed + 1000;
    GaEngine random_search(random_options);
    RunToEnd(&random_search, Target);
    random_sum += testing::NormalisedDistance(Decode(random_search.best().chromosome),
                                              testing::ExampleTarget());
  }
  *random_search_distance = random_sum / 5;
  return ga_sum / 5;
}

TEST(Convergence, GenerationalReachesTheTarget) {
  GaOptions options;
  options.population = 60;
  options.generations = 80;  // 60 + 79 x 56 = 4484 evaluations
  options.elitism = 4;
  options.selection_pressure = 2.0;
  options.mutation_rate = 0.02;
  double random_distance = 0.0;
  const double distance = MeanBestDistance(options, &random_distance);
  EXPECT_LT(distance, 0.05);
  EXPECT_LT(distance, 0.5 * random_distance);
  std::printf("generational mean distance %.4f, random search %.4f\n", distance, random_distance);
}

TEST(Convergence, SteadyStateReachesTheTarget) {
  GaOptions options;
  options.mode = GaMode::kSteadyState;
  options.population = 40;
  options.generations = 250;  // 40 + 249 x 10 = 2530 evaluations
  options.mutation_rate = 0.05;
  double random_distance = 0.0;
  const double distance = MeanBestDistance(options, &random_distance);
  EXPECT_LT(distance, 0.05);
  EXPECT_LT(distance, 0.5 * random_distance);
  std::printf("steady-state mean distance %.4f, random search %.4f\n", distance, random_distance);
}

}  // namespace
}  // namespace galimo
