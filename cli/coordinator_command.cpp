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
  endpoints.public_key = coordinator.public_key();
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
  cmd->add_option("--secret-key", opt->service.secret_key,
                  "the coordinator's CURVE key (NAME.key from galimo keygen): authenticate every "
                  "peer; without it both endpoints must be loopback")
      ->envname("GALIMO_SECRET_KEY");
  cmd->add_option("--worker-keys", opt->service.worker_keys,
                  "directory of *.pub (or one file): the workers admitted")
      ->envname("GALIMO_WORKER_KEYS");
  cmd->add_option("--admin-keys", opt->service.admin_keys,
                  "directory of *.pub (or one file): control clients that may submit, cancel, "
                  "resume and read")
      ->envname("GALIMO_ADMIN_KEYS");
  cmd->add_option("--client-keys", opt->service.client_keys,
                  "directory of *.pub (or one file): control clients that may only read (status, "
                  "results, workers; the dashboard)")
      ->envname("GALIMO_CLIENT_KEYS");
  cmd->add_flag("--insecure", opt->service.insecure,
                "allow non-loopback endpoints without keys: anyone who reaches them can take "
                "tasks, post results and change jobs (prints a warning)");
  cmd->add_option("--durability", opt->service.durability,
                  "normal: a commit survives a killed coordinator (kill -9, crash); full: also a "
                  "power loss (one fsync per commit)")
      ->transform(EnumNames(kDurabilityNames));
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
      "counts, and a restart on the same --state-dir continues every unfinished job; busy\n"
      "workers keep their tasks across the restart). One coordinator per --state-dir (a lock).\n"
      "A failed write (disk full) stops the coordinator with exit 1 naming the file: memory and\n"
      "disk stay in agreement, and a restart continues from the last commit.\n"
      "Keys: galimo keygen; README, \"Running across machines\".");
  cmd->callback([opt, &exit_code] { exit_code = RunCoordinator(*opt); });
}

}  // namespace galimo::cli
