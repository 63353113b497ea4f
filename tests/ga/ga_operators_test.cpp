// Statistical tests of the GA operators. Every tolerance is 4 standard deviations of the
// binomial count it bounds (a fair implementation fails one slot with probability ~6e-5); the
// seeds are fixed, so a pass is reproducible.

#include "coordinator/ga/ga_operators.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <numeric>

#include "tests/ga/ga_test_util.hpp"

namespace galimo {
namespace {

using testing::BinomialTolerance;

Chromosome AllOnes() { return *Chromosome::Parse(std::string(Chromosome::kNumBits, '1')); }

TEST(SampleIndex, FrequenciesFollowTheWeights) {
  const std::vector<double> weights = {0.5, 0.0, 2.0, 1.0, 0.5};  // sum 4
  const double total = std::accumulate(weights.begin(), weights.end(), 0.0);
  Rng rng(7);
  constexpr int kDraws = 200000;
  std::vector<int> counts(weights.size(), 0);
  for (int i = 0; i < kDraws; ++i) ++counts[SampleIndex(weights, rng)];
  for (std::size_t i = 0; i < weights.size(); ++i) {
    const double p = weights[i] / total;
    EXPECT_NEAR(counts[i], kDraws * p, BinomialTolerance(kDraws, p) + 1e-9) << "slot " << i;
  }
  EXPECT_EQ(counts[1], 0);  // a zero weight is never drawn
}

TEST(SampleIndexExcept, NeverDrawsTheExcludedAndRenormalisesTheOthers) {
  const std::vector<double> weights = {0.1, 0.2, 0.3, 0.4};
  Rng rng(11);
  constexpr int kDraws = 100000;
  constexpr std::size_t kExcluded = 2;
  std::vector<int> counts(weights.size(), 0);
  for (int i = 0; i < kDraws; ++i) ++counts[SampleIndexExcept(weights, kExcluded, rng)];
  EXPECT_EQ(counts[kExcluded], 0);
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (i == kExcluded) continue;
    const double p = weights[i] / (1.0 - weights[kExcluded]);
    EXPECT_NEAR(counts[i], kDraws * p, BinomialTolerance(kDraws, p)) << "slot " << i;
  }
}

TEST(SampleIndexExcept, FallsBackToUniformWhenOnlyTheExcludedHasWeight) {
  const std::vector<double> weights = {0.0, 1.0, 0.0};  // SP = 2 style: all weight on one slot
  Rng rng(3);
  std::vector<int> counts(3, 0);
  for (int i = 0; i < 1000; ++i) ++counts[SampleIndexExcept(weights, 1, rng)];
  EXPECT_EQ(counts[1], 0);
  EXPECT_GT(counts[0], 0);
  EXPECT_GT(counts[2], 0);
}

TEST(RandomChromosome, BitsAreFairCoins) {
  Rng rng(5);
  constexpr int kChromosomes = 4000;
  std::vector<int> ones_per_bit(Chromosome::kNumBits, 0);
  for (int c = 0; c < kChromosomes; ++c) {
    const Chromosome x = RandomChromosome(rng);
    for (int i = 0; i < Chromosome::kNumBits; ++i) ones_per_bit[i] += x.bit(i);
  }
  for (int i = 0; i < Chromosome::kNumBits; ++i) {
    EXPECT_NEAR(ones_per_bit[i], kChromosomes * 0.5, BinomialTolerance(kChromosomes, 0.5))
        << "bit " << i;
  }
}

TEST(UniformCrossover, ChildrenAreComplementaryAndMixHalfAndHalf) {
  Rng rng(9);
  const Chromosome zeros;
  const Chromosome ones = AllOnes();
  constexpr int kPairs = 4000;
  std::vector<int> from_first_parent(Chromosome::kNumBits, 0);
  for (int k = 0; k < kPairs; ++k) {
    const auto [first, second] = UniformCrossover(zeros, ones, rng);
    ASSERT_EQ(first.word() ^ second.word(), ones.word()) << "children are not complementary";
    for (int i = 0; i < Chromosome::kNumBits; ++i) from_first_parent[i] += !first.bit(i);
  }
  for (int i = 0; i < Chromosome::kNumBits; ++i) {
    EXPECT_NEAR(from_first_parent[i], kPairs * 0.5, BinomialTolerance(kPairs, 0.5)) << "bit " << i;
  }
}

TEST(UniformCrossover, EveryChildBitComesFromAParent) {
  Rng rng(13);
  for (int k = 0; k < 1000; ++k) {
    const Chromosome a = RandomChromosome(rng);
    const Chromosome b = RandomChromosome(rng);
    const auto [first, second] = UniformCrossover(a, b, rng);
    // Where the parents agree the children carry that bit; where they differ, one child each.
    EXPECT_EQ(first.word() & second.word(), a.word() & b.word());
    EXPECT_EQ(first.word() | second.word(), a.word() | b.word());
  }
}

TEST(FlipMutation, MeasuredRateMatchesTheRate) {
  for (const double rate : {0.1, 0.01, 0.5}) {
    Rng rng(17);
    constexpr int kChromosomes = 5000;
    long flips = 0;
    for (int c = 0; c < kChromosomes; ++c) {
      Chromosome x;
      FlipMutation(&x, rate, rng);
      flips += std::popcount(x.word());
    }
    const double bits = double(kChromosomes) * Chromosome::kNumBits;
    EXPECT_NEAR(double(flips), bits * rate, BinomialTolerance(bits, rate)) << "rate " << rate;
  }
}

TEST(FlipMutation, RateZeroAndOneAreExact) {
  Rng rng(19);
  const Chromosome x = RandomChromosome(rng);
  Chromosome unchanged = x;
  FlipMutation(&unchanged, 0.0, rng);
  EXPECT_EQ(unchanged, x);
  Chromosome inverted = x;
  FlipMutation(&inverted, 1.0, rng);
  EXPECT_EQ(inverted.word() ^ x.word(), AllOnes().word());
}

TEST(SanitizeFitness, FailedEvaluationsBecomeZero) {
  EXPECT_EQ(SanitizeFitness(0.25), 0.25);
  EXPECT_EQ(SanitizeFitness(-1.0), 0.0);
  EXPECT_EQ(SanitizeFitness(std::nan("")), 0.0);
  EXPECT_EQ(SanitizeFitness(INFINITY), 0.0);
  EXPECT_EQ(SanitizeFitness(-INFINITY), 0.0);
}

TEST(BestWorstElites, TiesGoToTheLowestIndex) {
  std::vector<Individual> population(5);
  const double fitness[] = {2.0, 5.0, 1.0, 5.0, 1.0};
  for (int i = 0; i < 5; ++i) population[i].fitness = fitness[i];
  EXPECT_EQ(BestIndex(population), 1u);
  EXPECT_EQ(WorstIndex(population), 2u);
  EXPECT_EQ(EliteIndices(population, 3), (std::vector<std::size_t>{1, 3, 0}));
  EXPECT_EQ(EliteIndices(population, 0), std::vector<std::size_t>{});
}

}  // namespace
}  // namespace galimo
