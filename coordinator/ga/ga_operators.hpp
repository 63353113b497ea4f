#pragma once
// The GA's operators (pure): roulette sampling, the random chromosome, uniform crossover, flip
// mutation, and the best / worst / elite picks. GaEngine composes them; tests check them
// statistically. Every draw comes from the Rng passed in.

#include <cstddef>
#include <span>
#include <utility>
#include <vector>

#include "common/params/limo_params.hpp"
#include "common/random.hpp"
#include "coordinator/ga/ga_engine.hpp"

namespace galimo {

// Roulette wheel: index i with probability weights[i] / sum(weights). One Uniform() draw.
// Precondition: weights non-empty, each >= 0, sum > 0.
std::size_t SampleIndex(std::span<const double> weights, Rng& rng);

// As SampleIndex with weights[excluded] taken as 0 (a mate other than the first parent). If every
// other weight is 0 the mate is uniform over the others. Precondition: weights.size() >= 2.
std::size_t SampleIndexExcept(std::span<const double> weights, std::size_t excluded, Rng& rng);

// 55 fair coins (the top 55 bits of one NextU64()).
Chromosome RandomChromosome(Rng& rng);

// Uniform crossover (mixing ratio 0.5, docs/design.md, "GA"): bit i of the first child comes
// from `a` or `b` by a fair coin, the second child takes the other parent's bit (complementary
// children). One NextU64() draw.
std::pair<Chromosome, Chromosome> UniformCrossover(const Chromosome& a, const Chromosome& b,
                                                   Rng& rng);

// Flips each bit independently with probability `rate` (one Uniform() draw per bit).
void FlipMutation(Chromosome* chromosome, double rate, Rng& rng);

// Failed evaluations: NaN, infinite or negative fitness becomes 0.
double SanitizeFitness(double fitness);

// Index of the highest fitness, ties: the lowest index. Precondition: non-empty.
std::size_t BestIndex(std::span<const Individual> population);
// Index of the rank-0 member (lowest fitness, ties: the lowest index). Precondition: non-empty.
std::size_t WorstIndex(std::span<const Individual> population);
// The `count` best indices, best first (fitness descending, ties: lower index first).
std::vector<std::size_t> EliteIndices(std::span<const Individual> population, std::size_t count);

}  // namespace galimo
