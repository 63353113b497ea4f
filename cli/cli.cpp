#include "cli/cli.hpp"

#include <iostream>

#include <sys/resource.h>

#include <nlohmann/json.hpp>

namespace galimo::cli {

int Fail(std::string_view command, std::string_view message, int code) {
  std::cerr << "galimo " << command << ": error: " << message << '\n';
  return code;
}

double PeakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;  // Linux reports KiB
}

void PrintJson(const nlohmann::json& document) { std::cout << document.dump(2) << '\n'; }

}  // namespace galimo::cli
