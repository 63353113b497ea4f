// `galimo keygen`: a CURVE key pair for a coordinator, a worker or a control client.

#include <iostream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "proto/curve_keys.hpp"

namespace galimo::cli {
namespace {

struct KeygenOptions {
  std::string name;
  std::string out = ".";
  bool json = false;
};

int RunKeygen(const KeygenOptions& opt) {
  StatusOr<wire::CurveKey> key = wire::GenerateCurveKey(opt.name);
  if (!key.ok()) return Fail("keygen", key.message(), kExitUsage);
  if (Status written = wire::WriteCurveKey(opt.out, *key); !written.ok()) {
    return Fail("keygen", written.message());
  }
  const std::filesystem::path dir = opt.out;
  if (opt.json) {
    PrintJson({{"name", key->name},
               {"public_key", key->public_z85},
               {"secret_file", (dir / (key->name + ".key")).string()},
               {"public_file", (dir / (key->name + ".pub")).string()}});
  } else {
    std::cout << "wrote " << (dir / (key->name + ".key")).string() << " (secret, mode 0600) and "
              << (dir / (key->name + ".pub")).string() << " (public)\n";
  }
  return kExitOk;
}

}  // namespace

void AddKeygenCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<KeygenOptions>();
  CLI::App* cmd = app.add_subcommand(
      "keygen", "Write a CURVE key pair: NAME.key (secret, 0600) and NAME.pub (public)");
  cmd->add_option("--name", opt->name,
                  "the key's name: how the coordinator names the peer in logs and `galimo workers`")
      ->required();
  cmd->add_option("--out", opt->out, "directory to write into (created)")->capture_default_str();
  cmd->add_flag("--json", opt->json, "print JSON: name, public_key, secret_file, public_file");
  cmd->footer(
      "The coordinator takes its NAME.key (--secret-key) and directories of the *.pub it admits:\n"
      "--worker-keys, --admin-keys (submit, cancel, resume), --client-keys (read only). Workers\n"
      "and clients take their own NAME.key and the coordinator's NAME.pub (--coordinator-key).\n"
      "Existing files are never overwritten.");
  cmd->callback([opt, &exit_code] { exit_code = RunKeygen(*opt); });
}

}  // namespace galimo::cli
