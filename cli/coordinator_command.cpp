// `galimo coordinator`: the service's central process.

#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "coordinator/service/coordinator.hpp"

namespace galimo::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int RunCoordinator(const CoordinatorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) return Fail("coordinator", why, kExitUsage);
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(options);
  if (!coordinator.ok()) return Fail("coordinator", coordinator.message());
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::cout << "galimo coordinator: workers " << (*coordinator)->worker_endpoint() << " control "
            << (*coordinator)->control_endpoint() << std::endl;
  const Status run = (*coordinator)->Run(g_stop);
  if (!run.ok()) return Fail("coordinator", run.message());
  return kExitOk;
}

}  // namespace

void AddCoordinatorCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<CoordinatorOptions>();
  CLI::App* cmd = app.add_subcommand(
      "coordinator",
      "Run the coordinator: the GA of every job, task dispatch to workers, state in SQLite");
  cmd->add_option("--listen", opt->worker_endpoint, "ROUTER endpoint the workers connect to")
      ->capture_default_str();
  cmd->add_option("--control", opt->control_endpoint,
                  "endpoint for the CLI (submit, status, ...)")
      ->capture_default_str();
  cmd->add_option("--state-dir", opt->state_dir,
                  "directory of galimo.sqlite (jobs, generations, results, fitness cache); "
                  "unfinished jobs in it continue at start")
      ->capture_default_str();
  cmd->add_option("--heartbeat-ms", opt->heartbeat_ms, "heartbeat interval both ways [ms]")
      ->capture_default_str();
  cmd->add_option("--liveness", opt->liveness,
                  "missed heartbeats after which a worker is dead and its task requeued")
      ->capture_default_str();
  cmd->footer(
      "Stop with SIGTERM or SIGINT; kill -9 is safe too (every result is committed before it "
      "counts, and a restart on the same --state-dir continues every unfinished job).");
  cmd->callback([opt, &exit_code] { exit_code = RunCoordinator(*opt); });
}

}  // namespace galimo::cli
