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
//
// What each generation asks for (pending()):
//   generation 0 (both modes): options.seed_chromosomes in order, then random chromosomes (each
//     bit a fair coin) up to `population`.
//   generational, generation g > 0: the population - elitism children. The E elites are carried
//     with the fitness already known (never re-asked: evaluations are expensive and, being noisy,
//     a re-evaluation would only replace one draw by another). The new population is the elites
//     first (best first), then the children in pending() order. Children come in pairs: two
//     parents drawn independently by roulette over RankingProbabilities, uniform crossover with
//     probability crossover_rate (else copies), flip mutation per bit; when population - elitism
//     is odd the last pair's second child is dropped.
//   steady_state, generation g > 0: 2 K children of K pairs, bred from the population as it was
//     after generation g - 1. The first parent is drawn by ranking, its mate by ranking among the
//     other members (the seed code's scheme, docs/design.md, "GA"); if the two parents have the
//     same chromosome both are replaced by random chromosomes (the seed's allow_random_parent).
//     Crossover (crossover_rate, default 1 as in the seed) and mutation as above.
//     After Tell, child by child in order, a child replaces the current worst member only when
//     its fitness is strictly higher. Evaluations: population + (generations - 1) * 2 K.
//
// Ties: ranking puts the lower index lower among equal fitness (RankingProbabilities); the worst
// member (steady-state replacement) is the rank-0 one, i.e. the lowest index among the least fit;
// the best (history, best(), elites) is the lowest index among the fittest.
//
// Fitness: higher is better. Tell() maps a NaN, infinite or negative value to 0 (failed
// evaluations arrive as 0, the seed's "diverged run" value), so population fitness is always a
// finite number >= 0.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/enum_names.hpp"
#include "common/options.hpp"
#include "common/params/limo_params.hpp"
#include "common/random.hpp"
#include "common/status.hpp"

namespace galimo {

enum class GaMode {
  kGenerational,  // ranking selection, crossover, mutation, elitism; a new population each generation
  kSteadyState,   // the seed code's scheme: K pairs, 2 children each, a child replaces the worst if better
};

// "generational" / "steady_state" (the YAML spelling), and back; the message lists the choices.
inline constexpr EnumName<GaMode> kGaModeNames[] = {{GaMode::kGenerational, "generational"},
                                                    {GaMode::kSteadyState, "steady_state"}};
inline std::string_view ToString(GaMode mode) { return NameOf(kGaModeNames, mode); }
inline StatusOr<GaMode> ParseGaMode(std::string_view text) {
  return ParseEnum(kGaModeNames, text, "GA mode");
}

struct GaOptions {
  int population = 50;             // individuals per generation, [2, 100000]
  int generations = 50;            // generations including generation 0, [1, 100000]
  GaMode mode = GaMode::kGenerational;
  double selection_pressure = 1.5; // SP of linear ranking selection, [1, 2] (1 = uniform)
  double crossover_rate = 1.0;     // probability that a pair is recombined, [0, 1]
  double mutation_rate = 0.1;      // flip probability per bit, [0, 1]
  int elitism = 1;                 // best individuals copied unchanged (generational), [0, population)
  int pairs_per_iteration = 5;     // K of steady_state mode, [1, 100000]
  std::uint64_t seed = 1;          // seed of the engine's Rng
  std::vector<Chromosome> seed_chromosomes;  // placed first in generation 0, at most `population`

  static constexpr auto Fields() {
    using O = GaOptions;
    using options::Field;
    return std::tuple{
        Field{"population", &O::population, options::Closed(2, 100000)},
        Field{"generations", &O::generations, options::Closed(1, 100000)},
        Field{"mode", &O::mode},
        Field{"selection_pressure", &O::selection_pressure, options::Closed(1, 2)},
        Field{"crossover_rate", &O::crossover_rate, options::Closed(0, 1)},
        Field{"mutation_rate", &O::mutation_rate, options::Closed(0, 1)},
        Field{"elitism", &O::elitism, options::AtLeast(0)},
        Field{"pairs_per_iteration", &O::pairs_per_iteration, options::Closed(1, 100000)},
        Field{"seed", &O::seed},
        Field{"seed_chromosomes", &O::seed_chromosomes},
    };
  }
  void CheckRelations(options::Check& check) const;
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct Individual {
  Chromosome chromosome;
  double fitness = 0.0;  // >= 0, higher is better

  friend bool operator==(const Individual&, const Individual&) = default;
};

struct GenerationSummary {
  int generation = 0;
  double best_fitness = 0.0;
  double mean_fitness = 0.0;
  Chromosome best_chromosome;

  friend bool operator==(const GenerationSummary&, const GenerationSummary&) = default;
};

// Everything needed to continue a run: a checkpoint taken after any Tell().
struct GaState {
  int generation = 0;                  // index of the generation `pending` belongs to (== history
                                       // size; == options.generations once done)
  std::vector<Individual> population;  // the last completed generation (empty before generation 0)
  std::vector<Chromosome> pending;     // chromosomes awaiting fitness
  Rng::State rng{};
  std::vector<GenerationSummary> history;

  friend bool operator==(const GaState&, const GaState&) = default;
};

// Whether `state` can continue a run with `options` (population and pending sizes, generation,
// history length, fitness values); the message names the field at fault. Restore() requires it.
Status CheckGaState(const GaOptions& options, const GaState& state);

// Compact line-based text of a state (for the coordinator's SQLite checkpoint). Doubles are
// written in their shortest round-trip form, so ParseGaState(SerializeGaState(s)) == s exactly.
// Parse errors name the line and the field (e.g. "line 7 (population[2].fitness): ...").
std::string SerializeGaState(const GaState& state);
StatusOr<GaState> ParseGaState(std::string_view text);

class GaEngine {
 public:
  // Precondition: options.IsValid(nullptr).
  explicit GaEngine(GaOptions options);
  // Continue from a checkpoint taken with the same options.
  // Precondition: CheckGaState(options, state).ok().
  static GaEngine Restore(GaOptions options, GaState state);

  // The chromosomes whose fitness is needed to complete generation `generation()`; empty when done.
  const std::vector<Chromosome>& pending() const { return state_.pending; }
  // Fitness of pending() in index order (size must match). Completes the generation and breeds
  // the next one unless this was the last. Precondition (checked, aborts): !done() and
  // fitness.size() == pending().size().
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
  // Folds the told generation into the population (per mode) and records its summary.
  void Complete(std::vector<Individual> evaluated);
  std::vector<Chromosome> BreedGenerational();
  std::vector<Chromosome> BreedSteadyState();
  // Crossover (with probability crossover_rate) and mutation of one pair of parents.
  std::pair<Chromosome, Chromosome> MakeChildren(const Chromosome& a, const Chromosome& b);

  GaOptions options_;
  GaState state_;
  Rng rng_;
};

// Linear ranking probabilities (pure, exposed for tests): p_i = (2 - SP + 2 (SP - 1) r_i / (N - 1))
// / N with r_i = 0 for the worst; equal fitness is ranked by index (the lower index ranks lower).
std::vector<double> RankingProbabilities(std::span<const double> fitness, double selection_pressure);

}  // namespace galimo
