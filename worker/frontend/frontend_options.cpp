#include "worker/frontend/frontend_options.hpp"

#include "common/hash.hpp"

namespace galimo {
namespace {

// Bump when the frontend algorithm changes its output, so old caches become stale.
constexpr const char* kFrontendAlgorithm = "galimo-frontend-2";

}  // namespace

std::string FrontendOptionsFingerprint(const FrontendOptions& options) {
  return Fnv1aHex(std::string(kFrontendAlgorithm) + ";" + options::Fingerprint(options));
}

}  // namespace galimo
