// `galimo params`: decode a chromosome, or encode values into the nearest chromosome.

#include <iostream>
#include <memory>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/params/limo_params.hpp"

namespace galimo::cli {
namespace {

struct ParamsOptions {
  std::string chromosome;
  std::string values;
  Decoding decoding = Decoding::kScaled;
  bool json = false;
};

nlohmann::json ParamsJson(const Chromosome& chromosome, const LimoParams& params) {
  nlohmann::json out;
  out["chromosome"] = chromosome.ToString();
  for (const ParamSpec& spec : kParamTable) {
    const double v = spec.get(params);
    if (spec.integer) {
      out[std::string(spec.name)] = int(v);
    } else {
      out[std::string(spec.name)] = v;
    }
  }
  return out;
}

void PrintTable(const Chromosome& chromosome, const LimoParams& params, Decoding decoding) {
  std::cout << "chromosome  " << chromosome.ToString() << "  (" << ToString(decoding)
            << " decoding)\n";
  for (const ParamSpec& spec : kParamTable) {
    std::cout << "  " << spec.name << std::string(34 - spec.name.size(), ' ') << spec.get(params)
              << '\n';
  }
}

int RunParams(const ParamsOptions& opt) {
  const Decoding decoding = opt.decoding;
  if (opt.chromosome.empty() == opt.values.empty()) {
    return Fail("params", "give exactly one of --chromosome or --values", kExitUsage);
  }
  Chromosome chromosome;
  if (!opt.chromosome.empty()) {
    StatusOr<Chromosome> parsed = Chromosome::Parse(opt.chromosome);
    if (!parsed.ok()) return Fail("params", "--chromosome: " + parsed.message(), kExitUsage);
    chromosome = *parsed;
  } else {
    if (decoding != Decoding::kScaled) {
      return Fail("params", "--values encodes with the scaled decoding only", kExitUsage);
    }
    StatusOr<LimoParams> values = ParseValues(opt.values);
    if (!values.ok()) return Fail("params", "--values: " + values.message(), kExitUsage);
    chromosome = EncodeNearest(*values);
  }
  const LimoParams params = Decode(chromosome, decoding);
  if (opt.json) {
    PrintJson(ParamsJson(chromosome, params));
  } else {
    PrintTable(chromosome, params, decoding);
  }
  return kExitOk;
}

std::string ParameterTableHelp() {
  std::ostringstream s;
  s << "\nThe five tuned parameters (genes in this order, 11 bits each, most significant first):\n";
  for (const ParamSpec& spec : kParamTable) {
    s << "  " << spec.name << "  [" << spec.min << ", " << spec.max << "], step " << spec.step
      << ", stock " << spec.stock << "\n      " << spec.description << '\n';
  }
  s << "Decodings: scaled (gene g in [0, 2047] scaled onto the range) or reference (the seed\n"
       "paper's published ga.py: 10/11/10/10/10-bit slices, bits 10, 22, 33, 44 unused).\n";
  return s.str();
}

}  // namespace

void AddParamsCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<ParamsOptions>();
  CLI::App* cmd = app.add_subcommand(
      "params", "Decode a 55-bit chromosome into the five LIMO parameters, or encode values");
  cmd->add_option("--chromosome", opt->chromosome, "55 characters of 0/1 to decode");
  cmd->add_option("--values", opt->values,
                  "d,near,middle,far,mu (e.g. 0.95,400,400,400,0.9): print the nearest chromosome");
  cmd->add_option("--decoding", opt->decoding, "scaled (default) or reference")
      ->transform(EnumNames(kDecodingNames));
  cmd->add_flag("--json", opt->json, "print JSON (keys: chromosome and the parameter names)");
  cmd->footer(ParameterTableHelp());
  cmd->callback([opt, &exit_code] { exit_code = RunParams(*opt); });
}

}  // namespace galimo::cli
