#include "coordinator/ga/ga_engine.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <numeric>

#include "coordinator/ga/ga_operators.hpp"

namespace galimo {

namespace {

std::vector<double> FitnessOf(std::span<const Individual> population) {
  std::vector<double> fitness(population.size());
  for (std::size_t i = 0; i < population.size(); ++i) fitness[i] = population[i].fitness;
  return fitness;
}

GenerationSummary Summarize(int generation, std::span<const Individual> population) {
  GenerationSummary summary;
  summary.generation = generation;
  const Individual& best = population[BestIndex(population)];
  summary.best_fitness = best.fitness;
  summary.best_chromosome = best.chromosome;
  double sum = 0.0;
  for (const Individual& individual : population) sum += individual.fitness;  // index order
  summary.mean_fitness = sum / double(population.size());
  return summary;
}

// Generation 0: the seed chromosomes first, then fair coins up to the population size.
GaState InitialState(const GaOptions& options) {
  Rng rng(options.seed);
  GaState state;
  state.pending = options.seed_chromosomes;
  while (int(state.pending.size()) < options.population) {
    state.pending.push_back(RandomChromosome(rng));
  }
  state.rng = rng.state();
  return state;
}

}  // namespace



void GaOptions::CheckRelations(options::Check& check) const {
  check.Require(elitism < population, "elitism", "must be < population")
      .Require(seed_chromosomes.size() <= std::size_t(population), "seed_chromosomes",
               "holds more chromosomes than population");
}

std::vector<double> RankingProbabilities(std::span<const double> fitness,
                                         double selection_pressure) {
  const std::size_t n = fitness.size();
  if (n < 2) return std::vector<double>(n, 1.0);
  // Sort ascending by (fitness, index): position in that order is the rank r_i, 0 = worst.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return fitness[a] < fitness[b]; });
  // Linear ranking (docs/design.md, "GA"): p_i = (2 - SP + 2 (SP - 1) r_i / (N - 1)) / N.
  const double sp = selection_pressure;
  std::vector<double> probabilities(n);
  for (std::size_t rank = 0; rank < n; ++rank) {
    probabilities[order[rank]] = (2.0 - sp + 2.0 * (sp - 1.0) * double(rank) / double(n - 1)) /
                                 double(n);
  }
  return probabilities;
}

// ---------------------------------------------------------------------------------------------

GaEngine::GaEngine(GaOptions options) : GaEngine(options, InitialState(options)) {}

GaEngine::GaEngine(GaOptions options, GaState state)
    : options_(std::move(options)), state_(std::move(state)) {
  rng_.set_state(state_.rng);
}

GaEngine GaEngine::Restore(GaOptions options, GaState state) {
  return GaEngine(std::move(options), std::move(state));
}

const Individual& GaEngine::best() const {
  return state_.population[BestIndex(state_.population)];
}

void GaEngine::Tell(std::span<const double> fitness) {
  // A violated precondition is a caller bug; continuing would corrupt the run.
  if (done() || fitness.size() != state_.pending.size()) std::abort();
  std::vector<Individual> evaluated(fitness.size());
  for (std::size_t i = 0; i < fitness.size(); ++i) {
    evaluated[i] = {state_.pending[i], SanitizeFitness(fitness[i])};
  }
  Complete(std::move(evaluated));
  ++state_.generation;
  state_.pending.clear();
  if (state_.generation < options_.generations) {
    state_.pending = options_.mode == GaMode::kGenerational ? BreedGenerational()
                                                            : BreedSteadyState();
  }
  state_.rng = rng_.state();
}

void GaEngine::Complete(std::vector<Individual> evaluated) {
  std::vector<Individual>& population = state_.population;
  if (state_.generation == 0) {
    population = std::move(evaluated);
  } else if (options_.mode == GaMode::kGenerational) {
    // Elites first (best first), with their known fitness, then the children in pending order.
    std::vector<Individual> next;
    next.reserve(population.size());
    for (std::size_t i : EliteIndices(population, std::size_t(options_.elitism))) {
      next.push_back(population[i]);
    }
    next.insert(next.end(), evaluated.begin(), evaluated.end());
    population = std::move(next);
  } else {
    // Steady state (docs/design.md, "GA"): each child, in order, replaces the current worst
    // member only when strictly better.
    for (Individual& child : evaluated) {
      const std::size_t worst = WorstIndex(population);
      if (child.fitness > population[worst].fitness) population[worst] = std::move(child);
    }
  }
  state_.history.push_back(Summarize(state_.generation, population));
}

std::vector<Chromosome> GaEngine::BreedGenerational() {
  const std::vector<Individual>& population = state_.population;
  const std::vector<double> weights =
      RankingProbabilities(FitnessOf(population), options_.selection_pressure);
  const std::size_t count = population.size() - std::size_t(options_.elitism);
  std::vector<Chromosome> children;
  children.reserve(count);
  while (children.size() < count) {
    const Chromosome& a = population[SampleIndex(weights, rng_)].chromosome;
    const Chromosome& b = population[SampleIndex(weights, rng_)].chromosome;
    auto [first, second] = MakeChildren(a, b);
    children.push_back(first);
    if (children.size() < count) children.push_back(second);
  }
  return children;
}

std::vector<Chromosome> GaEngine::BreedSteadyState() {
  const std::vector<Individual>& population = state_.population;
  const std::vector<double> weights =
      RankingProbabilities(FitnessOf(population), options_.selection_pressure);
  std::vector<Chromosome> children;
  children.reserve(2 * std::size_t(options_.pairs_per_iteration));
  for (int pair = 0; pair < options_.pairs_per_iteration; ++pair) {
    const std::size_t i = SampleIndex(weights, rng_);
    const std::size_t j = SampleIndexExcept(weights, i, rng_);
    Chromosome a = population[i].chromosome;
    Chromosome b = population[j].chromosome;
    if (a == b) {  // the seed's allow_random_parent: two fresh random parents
      a = RandomChromosome(rng_);
      b = RandomChromosome(rng_);
    }
    auto [first, second] = MakeChildren(a, b);
    children.push_back(first);
    children.push_back(second);
  }
  return children;
}

std::pair<Chromosome, Chromosome> GaEngine::MakeChildren(const Chromosome& a,
                                                         const Chromosome& b) {
  std::pair<Chromosome, Chromosome> children{a, b};
  if (rng_.Bernoulli(options_.crossover_rate)) children = UniformCrossover(a, b, rng_);
  FlipMutation(&children.first, options_.mutation_rate, rng_);
  FlipMutation(&children.second, options_.mutation_rate, rng_);
  return children;
}

}  // namespace galimo
