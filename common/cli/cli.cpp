#include "common/cli/cli.hpp"

#include <iostream>

#include <nlohmann/json.hpp>

namespace galimo::cli {

int Fail(std::string_view command, std::string_view message, int code) {
  std::cerr << "galimo " << command << ": error: " << message << '\n';
  return code;
}

void PrintJson(const nlohmann::json& document) { std::cout << document.dump(2) << '\n'; }

}  // namespace galimo::cli
