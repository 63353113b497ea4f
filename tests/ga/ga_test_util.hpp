#pragma once
// Shared helpers of the GA tests: a known fitness function of the decoded parameters, a driver
// that runs an engine to the end, and the binomial tolerance every statistical test states.

#include <cmath>
#include <functional>
#include <vector>

#include "common/params/limo_params.hpp"
#include "coordinator/ga/ga_engine.hpp"

namespace galimo::testing {

// Euclidean distance of the decoded parameters to `target`, each parameter divided by its range
// (so every parameter counts alike; the maximum distance is sqrt(5)).
inline double NormalisedDistance(const LimoParams& params, const LimoParams& target) {
  double sum = 0.0;
  for (const ParamSpec& spec : kParamTable) {
    const double d = (spec.get(params) - spec.get(target)) / (spec.max - spec.min);
    sum += d * d;
  }
  return std::sqrt(sum);
}

// fitness = 1 / (1 + distance of Decode(c) to target): 1 exactly at the target.
inline double TargetFitness(const Chromosome& chromosome, const LimoParams& target) {
  return 1.0 / (1.0 + NormalisedDistance(Decode(chromosome), target));
}

inline LimoParams ExampleTarget() {
  LimoParams target;
  target.outlier_rejection_quantile = 0.3;
  target.max_number_landmarks_near_bin = 700;
  target.max_number_landmarks_middle_bin = 150;
  target.max_number_landmarks_far_bin = 850;
  target.shrubbery_weight = 0.6;
  return target;
}

using FitnessFn = std::function<double(const Chromosome&)>;

inline std::vector<double> EvaluateAll(const std::vector<Chromosome>& batch, const FitnessFn& f) {
  std::vector<double> fitness;
  fitness.reserve(batch.size());
  for (const Chromosome& c : batch) fitness.push_back(f(c));
  return fitness;
}

// Runs until done; returns the number of evaluations asked for.
inline int RunToEnd(GaEngine* engine, const FitnessFn& f) {
  int evaluations = 0;
  while (!engine->done()) {
    evaluations += int(engine->pending().size());
    engine->Tell(EvaluateAll(engine->pending(), f));
  }
  return evaluations;
}

// Tolerance of a binomial count: `sigmas` standard deviations of n trials with probability p.
inline double BinomialTolerance(double n, double p, double sigmas = 4.0) {
  return sigmas * std::sqrt(n * p * (1.0 - p));
}

}  // namespace galimo::testing
