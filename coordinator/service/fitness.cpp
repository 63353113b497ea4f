#include "coordinator/service/fitness.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace galimo {



double ComputeFitness(FitnessKind kind, std::span<const std::optional<double>> errors) {
  if (errors.empty()) return 0.0;
  double sum = 0.0;
  for (const std::optional<double>& error : errors) {
    if (!error.has_value() || !std::isfinite(*error) || *error < 0.0) return 0.0;
    const double e = std::max(*error, kMinError);
    sum += kind == FitnessKind::kInverseMeanError ? e : 1.0 / e;
  }
  const double mean = sum / static_cast<double>(errors.size());
  return kind == FitnessKind::kInverseMeanError ? 1.0 / mean : mean;
}

}  // namespace galimo
