#pragma once
// Shared conventions of the `galimo` subcommands: exit codes, error printing, JSON output.
// The subcommands themselves are declared in cli/commands.hpp.

#include <string_view>

#include <nlohmann/json_fwd.hpp>

namespace CLI {
class App;
}

namespace galimo::cli {

enum ExitCode : int {
  kExitOk = 0,       // the command did what was asked
  kExitFailure = 1,  // it could not (bad data, unreachable service, failed evaluation)
  kExitUsage = 2,    // the command line itself is wrong
};

// Prints "galimo <command>: error: <message>" to stderr and returns `code`.
int Fail(std::string_view command, std::string_view message, int code = kExitFailure);

// Peak resident set size of this process [MiB] (getrusage ru_maxrss), for the benchmarks.
double PeakRssMiB();

// Prints a JSON document on stdout (two-space indentation, trailing newline).
void PrintJson(const nlohmann::json& document);

}  // namespace galimo::cli
