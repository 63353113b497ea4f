#pragma once
// The genetic algorithm (pure): ask / tell over 55-bit chromosomes.
//
//   GaEngine ga(options);
//   while (!ga.done()) {
//     const std::vector<Chromosome>& batch = ga.pending();   // what needs a fitness now
//     ga.Tell(EvaluateAll(batch));                           // fitness in the same index order
//   }
//
// The engine never sees the order in which evaluations finish: it asks for a list and receives
// the list's fitness in index order. All randomness comes from one Rng (common/random.hpp) whose
// state is part of GaState, so Restore(SaveState()) continues exactly as an uninterrupted run.
//
// Generations: generation 0 is the initial population (random, plus the optional seed
// chromosomes); options.generations counts every generation including generation 0, so a 12 x 5
// job evaluates generations 0..4. In steady_state mode a "generation" is one iteration of K pairs.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "common/params/limo_params.hpp"
#include "common/random.hpp"

namespace galimo {

enum class GaMode {
  kGenerational,  // ranking selection, crossover, mutation, elitism; a new population each generation
  kSteadyState,   // the seed code's scheme: K pairs, 2 children each, a child replaces the worst if better
};

struct GaOptions {
  int population = 50;             // individuals per generation, >= 2
  int generations = 50;            // generations including generation 0, >= 1
  GaMode mode = GaMode::kGenerational;
  double selection_pressure = 1.5; // SP of linear ranking selection, [1, 2] (1 = uniform)
  double crossover_rate = 1.0;     // probability that a pair is recombined, [0, 1]
  double mutation_rate = 0.1;      // flip probability per bit, [0, 1]
  int elitism = 1;                 // best individuals copied unchanged (generational), [0, population)
  int pairs_per_iteration = 5;     // K of steady_state mode, >= 1
  std::uint64_t seed = 1;          // seed of the engine's Rng
  std::vector<Chromosome> seed_chromosomes;  // placed first in generation 0, at most `population`

  bool IsValid(std::string* why) const;
};

struct Individual {
  Chromosome chromosome;
  double fitness = 0.0;  // >= 0, higher is better
};

struct GenerationSummary {
  int generation = 0;
  double best_fitness = 0.0;
  double mean_fitness = 0.0;
  Chromosome best_chromosome;
};

// Everything needed to continue a run: a checkpoint taken after any Tell().
struct GaState {
  int generation = 0;                  // index of the generation `pending` belongs to
  std::vector<Individual> population;  // the last completed generation (empty before generation 0)
  std::vector<Chromosome> pending;     // chromosomes awaiting fitness
  Rng::State rng{};
  std::vector<GenerationSummary> history;
};

class GaEngine {
 public:
  // Precondition: options.IsValid(nullptr).
  explicit GaEngine(GaOptions options);
  // Continue from a checkpoint taken with the same options.
  static GaEngine Restore(GaOptions options, GaState state);

  // The chromosomes whose fitness is needed to complete generation `generation()`; empty when done.
  const std::vector<Chromosome>& pending() const { return state_.pending; }
  // Fitness of pending() in index order (size must match). Completes the generation and breeds
  // the next one unless this was the last.
  void Tell(std::span<const double> fitness);

  bool done() const { return state_.pending.empty(); }
  int generation() const { return state_.generation; }
  const GaOptions& options() const { return options_; }
  const std::vector<Individual>& population() const { return state_.population; }
  const std::vector<GenerationSummary>& history() const { return state_.history; }
  // Best individual seen in the last completed generation. Precondition: history() not empty.
  const Individual& best() const;

  const GaState& state() const { return state_; }

 private:
  GaEngine(GaOptions options, GaState state);
  GaOptions options_;
  GaState state_;
  Rng rng_;
};

// Linear ranking probabilities (pure, exposed for tests): p_i = (2 - SP + 2 (SP - 1) r_i / (N - 1)) / N
// with r_i = 0 for the worst; equal fitness is ranked by index (the lower index ranks lower).
std::vector<double> RankingProbabilities(std::span<const double> fitness, double selection_pressure);

}  // namespace galimo
