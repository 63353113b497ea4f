#pragma once
// Fitness of one chromosome from its per-sequence errors (pure).
//
// The seed code's fitness is 1 / mean error over the fitness sequences (its `1/rmse_avg`, the mean
// taken per sequence); the paper's Algorithm 1 describes the mean of the inverse errors instead.
// Both are offered. A sequence whose evaluation failed (or has no value for the job's metric)
// gives the chromosome fitness 0. See docs/design.md, "Fitness".

#include <optional>
#include <span>
#include <string_view>

#include "common/enum_names.hpp"
#include "common/status.hpp"

namespace galimo {

enum class FitnessKind {
  kInverseMeanError,  // 1 / mean_s(e_s), the seed code
  kMeanInverseError,  // mean_s(1 / e_s), the paper's text
};

inline constexpr EnumName<FitnessKind> kFitnessKindNames[] = {
    {FitnessKind::kInverseMeanError, "inverse_mean_error"},
    {FitnessKind::kMeanInverseError, "mean_inverse_error"}};
inline std::string_view ToString(FitnessKind kind) { return NameOf(kFitnessKindNames, kind); }
inline StatusOr<FitnessKind> ParseFitnessKind(std::string_view text) {
  return ParseEnum(kFitnessKindNames, text, "fitness");
}

// Errors smaller than this are treated as this value, so a perfect sequence gives a large but
// finite fitness.
inline constexpr double kMinError = 1e-9;

// errors[s] = the metric's error on fitness sequence s, nullopt when it failed. Empty -> 0.
double ComputeFitness(FitnessKind kind, std::span<const std::optional<double>> errors);

}  // namespace galimo
