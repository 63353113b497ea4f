#pragma once
// Shared conventions of the `galimo` subcommands: exit codes, error printing, JSON output.
// The subcommands themselves are declared in cli/commands.hpp.

#include <map>
#include <string>
#include <string_view>

#include <CLI/CLI.hpp>
#include <nlohmann/json_fwd.hpp>

#include "common/enum_names.hpp"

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

// An option whose value is one of an enum's names (common/enum_names.hpp): CLI11 checks the text
// ("--output: unknown value 'x' (online or refined)", exit 2) and stores the enum value.
//   cmd->add_option("--output", opt->output)->transform(EnumNames(kPoseOutputNames));
template <class E, std::size_t N>
CLI::Validator EnumNames(const EnumName<E> (&table)[N]) {
  std::map<std::string, std::string, std::less<>> values;  // name -> the value as CLI11 reads it
  for (const EnumName<E>& entry : table) {
    values.emplace(std::string(entry.name), std::to_string(static_cast<long long>(entry.value)));
  }
  const std::string names = ListNames(table);
  return CLI::Validator(
      [values, names](std::string& text) -> std::string {
        const auto it = values.find(text);
        if (it == values.end()) return "unknown value '" + text + "' (" + names + ")";
        text = it->second;
        return {};
      },
      names);
}

}  // namespace galimo::cli
