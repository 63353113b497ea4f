#include "worker/frontend/frontend_options.hpp"

namespace galimo {

bool FrontendOptions::IsValid(std::string* why) const {
  std::string reason;
  if (!tracker.IsValid(&reason)) {
    if (why != nullptr) *why = "tracker." + reason;
    return false;
  }
  if (!labels.IsValid(&reason)) {
    if (why != nullptr) *why = "labels." + reason;
    return false;
  }
  if (!depth.IsValid(&reason)) {
    if (why != nullptr) *why = "depth." + reason;
    return false;
  }
  return true;
}

}  // namespace galimo
