// `galimo coordinator`: the service's central process.

#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "coordinator/service/coordinator.hpp"
#include "proto/endpoint_file.hpp"

namespace galimo::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct CoordinatorCommandOptions {
  CoordinatorOptions service;
  std::string endpoint_file;   // where to publish the bound endpoints (empty: nowhere)
  std::string advertise_host;  // host name written for a wildcard bind (default: this machine's)
};

std::string HostName() {
  char name[256] = {};
  if (::gethostname(name, sizeof name - 1) != 0) return "localhost";
  return name;
}

// The endpoints as peers reach them, for --endpoint-file.
wire::CoordinatorEndpoints Published(const Coordinator& coordinator, const std::string& host) {
  wire::CoordinatorEndpoints endpoints;
  endpoints.worker = wire::AdvertisedEndpoint(coordinator.worker_endpoint(), host);
  endpoints.control = wire::AdvertisedEndpoint(coordinator.control_endpoint(), host);
  endpoints.host = HostName();
  endpoints.pid = ::getpid();
  return endpoints;
}

int RunCoordinator(const CoordinatorCommandOptions& opt) {
  std::string why;
  if (!opt.service.IsValid(&why)) return Fail("coordinator", why, kExitUsage);
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(opt.service);
  if (!coordinator.ok()) return Fail("coordinator", coordinator.message());
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::cout << "galimo coordinator: workers " << (*coordinator)->worker_endpoint() << " control "
            << (*coordinator)->control_endpoint() << std::endl;
  if (!opt.endpoint_file.empty()) {
    const std::string host = opt.advertise_host.empty() ? HostName() : opt.advertise_host;
    const Status written = wire::WriteEndpointFile(opt.endpoint_file, Published(**coordinator, host));
    if (!written.ok()) return Fail("coordinator", written.message());
  }
  const Status run = (*coordinator)->Run(g_stop);
  if (!opt.endpoint_file.empty()) {
    std::error_code ignored;
    std::filesystem::remove(opt.endpoint_file, ignored);
  }
  if (!run.ok()) return Fail("coordinator", run.message());
  return kExitOk;
}

}  // namespace

void AddCoordinatorCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<CoordinatorCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "coordinator",
      "Run the coordinator: the GA of every job, task dispatch to workers, state in SQLite");
  cmd->add_option("--listen", opt->service.worker_endpoint, "ROUTER endpoint the workers connect to")
      ->capture_default_str();
  cmd->add_option("--control", opt->service.control_endpoint,
                  "endpoint for the CLI (submit, status, ...)")
      ->capture_default_str();
  cmd->add_option("--state-dir", opt->service.state_dir,
                  "directory of galimo.sqlite (jobs, generations, results, fitness cache); "
                  "unfinished jobs in it continue at start")
      ->capture_default_str();
  cmd->add_option("--heartbeat-ms", opt->service.heartbeat_ms, "heartbeat interval both ways [ms]")
      ->capture_default_str();
  cmd->add_option("--liveness", opt->service.liveness,
                  "missed heartbeats after which a worker is dead and its task requeued")
      ->capture_default_str();
  cmd->add_option("--endpoint-file", opt->endpoint_file,
                  "write the bound endpoints here once listening (worker=, control=, host=, pid=; "
                  "workers take it as --coordinator-file); removed at a clean exit");
  cmd->add_option("--advertise-host", opt->advertise_host,
                  "host name written to --endpoint-file for a wildcard bind such as "
                  "tcp://0.0.0.0:5555 (default: this machine's host name)");
  cmd->footer(
      "Stop with SIGTERM or SIGINT; kill -9 is safe too (every result is committed before it "
      "counts, and a restart on the same --state-dir continues every unfinished job).");
  cmd->callback([opt, &exit_code] { exit_code = RunCoordinator(*opt); });
}

}  // namespace galimo::cli
