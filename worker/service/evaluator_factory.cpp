#include "worker/service/evaluator_factory.hpp"

#include "worker/limo/limo_evaluator.hpp"
#include "worker/service/analytic_evaluator.hpp"

namespace galimo {
namespace {

StatusOr<std::unique_ptr<Evaluator>> MakeAnalytic(const std::string& spec) {
  AnalyticEvaluatorOptions options;
  if (spec.size() > 8) {
    if (spec[8] != ':') return Status::Error("--evaluator '" + spec + "': expected analytic[:DELAY_MS]");
    try {
      std::size_t used = 0;
      options.delay_ms = std::stoi(spec.substr(9), &used);
      if (used != spec.size() - 9) throw std::invalid_argument("trailing text");
    } catch (const std::exception&) {
      return Status::Error("--evaluator '" + spec + "': DELAY_MS must be an integer");
    }
  }
  std::string why;
  if (!options.IsValid(&why)) return Status::Error("--evaluator '" + spec + "': " + why);
  return std::unique_ptr<Evaluator>(std::make_unique<AnalyticEvaluator>(options));
}

}  // namespace

StatusOr<std::unique_ptr<Evaluator>> MakeEvaluator(const std::string& spec,
                                                   const std::filesystem::path& cache_dir) {
  if (spec.rfind("analytic", 0) == 0) return MakeAnalytic(spec);
  if (spec == "limo") {
    LimoEvaluatorOptions options;
    options.cache_dir = cache_dir;
    return MakeLimoEvaluator(options);
  }
  return Status::Error("unknown --evaluator '" + spec + "' (expected limo or analytic[:DELAY_MS])");
}

}  // namespace galimo
