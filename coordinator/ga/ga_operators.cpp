#include "coordinator/ga/ga_operators.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

namespace galimo {

namespace {

// The wheel scan: the first index whose cumulative weight exceeds `target`. Rounding can leave
// `target` at or above the last partial sum; the last positive-weight index takes that sliver.
std::size_t ScanWheel(std::span<const double> weights, double target, std::size_t excluded) {
  double cumulative = 0.0;
  std::size_t last_positive = weights.size();
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (i == excluded || weights[i] <= 0.0) continue;
    cumulative += weights[i];
    last_positive = i;
    if (target < cumulative) return i;
  }
  assert(last_positive < weights.size());
  return last_positive;
}

double SumExcept(std::span<const double> weights, std::size_t excluded) {
  double total = 0.0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (i != excluded) total += weights[i];
  }
  return total;
}

}  // namespace

std::size_t SampleIndex(std::span<const double> weights, Rng& rng) {
  const double total = SumExcept(weights, weights.size());
  return ScanWheel(weights, rng.Uniform() * total, weights.size());
}

std::size_t SampleIndexExcept(std::span<const double> weights, std::size_t excluded, Rng& rng) {
  assert(weights.size() >= 2);
  const double total = SumExcept(weights, excluded);
  if (total <= 0.0) {
    // Only the excluded member has weight (SP = 2 with N = 2): any other member, uniformly.
    const std::size_t pick = rng.UniformIndex(weights.size() - 1);
    return pick < excluded ? pick : pick + 1;
  }
  return ScanWheel(weights, rng.Uniform() * total, excluded);
}

Chromosome RandomChromosome(Rng& rng) {
  const std::uint64_t coins = rng.NextU64() >> (64 - Chromosome::kNumBits);
  Chromosome c;
  for (int i = 0; i < Chromosome::kNumBits; ++i) c.set_bit(i, (coins >> i) & 1u);
  return c;
}

std::pair<Chromosome, Chromosome> UniformCrossover(const Chromosome& a, const Chromosome& b,
                                                   Rng& rng) {
  const std::uint64_t coins = rng.NextU64() >> (64 - Chromosome::kNumBits);
  Chromosome first = a;
  Chromosome second = b;
  for (int i = 0; i < Chromosome::kNumBits; ++i) {
    if ((coins >> i) & 1u) continue;  // heads: first child keeps a's bit, second keeps b's
    first.set_bit(i, b.bit(i));
    second.set_bit(i, a.bit(i));
  }
  return {first, second};
}

void FlipMutation(Chromosome* chromosome, double rate, Rng& rng) {
  for (int i = 0; i < Chromosome::kNumBits; ++i) {
    if (rng.Bernoulli(rate)) chromosome->flip_bit(i);
  }
}

double SanitizeFitness(double fitness) {
  return std::isfinite(fitness) && fitness > 0.0 ? fitness : 0.0;
}

std::size_t BestIndex(std::span<const Individual> population) {
  assert(!population.empty());
  std::size_t best = 0;
  for (std::size_t i = 1; i < population.size(); ++i) {
    if (population[i].fitness > population[best].fitness) best = i;
  }
  return best;
}

std::size_t WorstIndex(std::span<const Individual> population) {
  assert(!population.empty());
  std::size_t worst = 0;
  for (std::size_t i = 1; i < population.size(); ++i) {
    if (population[i].fitness < population[worst].fitness) worst = i;
  }
  return worst;
}

std::vector<std::size_t> EliteIndices(std::span<const Individual> population, std::size_t count) {
  std::vector<std::size_t> order(population.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return population[x].fitness > population[y].fitness;
  });
  order.resize(std::min(count, order.size()));
  return order;
}

}  // namespace galimo
