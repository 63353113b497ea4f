// `galimo worker`: evaluate tasks for a coordinator until SIGTERM / SIGINT.

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "worker/service/evaluator_factory.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint_file.hpp"
#include "worker/service/worker_service.hpp"

namespace galimo::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

// Exit code of a worker that gave up a hung evaluation (EX_TEMPFAIL): its supervisor (systemd,
// Slurm --requeue, a loop) should start it again.
constexpr int kExitHung = 75;

struct WorkerCommandOptions {
  WorkerOptions service;
  std::string secret_key;       // --secret-key: this worker's CURVE key
  std::string coordinator_key;  // --coordinator-key: the coordinator's public key
  std::vector<std::string> datasets;
  std::string cache_dir = "galimo-cache";
  std::string evaluator = "limo";
};

// The worker's CURVE keys: its own pair, and the coordinator's public key from --coordinator-key
// or the endpoint file (read again at every reconnect).
Status ResolveKeys(WorkerCommandOptions& opt) {
  if (opt.secret_key.empty()) {
    if (!opt.coordinator_key.empty()) return Status::Error("--coordinator-key needs --secret-key");
    return Status::Ok();
  }
  StatusOr<wire::CurveKey> own = wire::ReadSecretKey(opt.secret_key);
  if (!own.ok()) return own.status();
  wire::CurveClientKeys keys{*own, ""};
  if (!opt.coordinator_key.empty()) {
    StatusOr<wire::CurveKey> server = wire::ReadPublicKey(opt.coordinator_key);
    if (!server.ok()) return server.status();
    keys.server_public_z85 = server->public_z85;
  } else if (opt.service.coordinator_file.empty()) {
    return Status::Error("--secret-key needs the coordinator's public key: --coordinator-key or "
                         "--coordinator-file");
  }
  opt.service.keys = keys;
  return Status::Ok();
}

std::string HostName() {
  char name[256] = {};
  ::gethostname(name, sizeof name - 1);
  return name;
}

// "worker NAME on host H" (the default name is made later, by the service): which worker of
// which node a failure or a warning concerns, in a log of many.
std::string Who(const WorkerCommandOptions& opt) {
  return "worker " + (opt.service.worker_id.empty() ? std::string() : opt.service.worker_id + " ") +
         "on host " + HostName();
}

// Whether the coordinator named by an endpoint file is known to be gone: the file was written on
// this host by a process that no longer runs. Unknown (false) for another host.
bool WriterGone(const wire::CoordinatorEndpoints& endpoints) {
  const std::string host = HostName();
  const std::string short_host = host.substr(0, host.find('.'));
  const bool here = endpoints.host == host || endpoints.host == short_host ||
                    endpoints.host == "localhost";
  return here && endpoints.pid > 0 && ::kill(static_cast<pid_t>(endpoints.pid), 0) != 0 &&
         errno == ESRCH;
}

// Says what the endpoint file holds before the first connection: without it, a worker started
// before its coordinator, or after the coordinator died and left the file behind, only repeats
// "no answer from the coordinator" (docs/design.md, "Liveness, leases and retries"). An error only for a file
// of a coordinator without keys given to a worker with keys: no connection could ever work.
Status DescribeEndpointFile(const WorkerCommandOptions& opt) {
  const std::filesystem::path& file = opt.service.coordinator_file;
  const std::string wait = "waiting: the worker reads the file again before every reconnect (" +
                           std::to_string(opt.service.reconnect_initial_ms) + " ms apart, doubling to " +
                           std::to_string(opt.service.reconnect_max_ms) + " ms)";
  std::error_code ec;
  if (!std::filesystem::exists(file, ec)) {
    spdlog::warn("{}: endpoint file {} does not exist (yet): no coordinator has published its "
                 "endpoints there (galimo coordinator --endpoint-file {}); {}",
                 Who(opt), file.string(), file.string(), wait);
    return Status::Ok();
  }
  StatusOr<wire::CoordinatorEndpoints> read = wire::ReadEndpointFile(file);
  if (!read.ok()) {
    spdlog::warn("{}: {}; {}", Who(opt), read.message(), wait);
    return Status::Ok();
  }
  if (opt.service.keys && opt.coordinator_key.empty() && read->public_key.empty()) {
    return Status::Error(file.string() + " has no public_key=: its coordinator (pid " +
                         std::to_string(read->pid) + " on " + read->host + ") runs without keys, "
                         "this worker with --secret-key; give both keys or neither");
  }
  const auto written = std::filesystem::last_write_time(file, ec);
  const long age_s = ec ? -1L : static_cast<long>(std::chrono::duration_cast<std::chrono::seconds>(
                                    std::filesystem::file_time_type::clock::now() - written).count());
  const std::string origin = "coordinator pid " + std::to_string(read->pid) + " on " + read->host +
                             ", written " + std::to_string(age_s) + " s ago";
  if (WriterGone(*read)) {
    spdlog::warn("{}: endpoint file {} is stale: it names {} of {}, which no longer runs (killed "
                 "before it could remove the file); {}", Who(opt), file.string(), read->worker,
                 origin, wait);
    return Status::Ok();
  }
  spdlog::info("{}: endpoint file {} names {} ({}); if 'no answer from the coordinator' follows again and "
               "again, nothing answers there: the file is stale (a coordinator that was killed or "
               "lost its node leaves it behind) or a firewall blocks the port",
               Who(opt), file.string(), read->worker, origin);
  return Status::Ok();
}

int RunWorker(WorkerCommandOptions& opt) {
  std::string why;
  if (!opt.service.IsValid(&why)) return Fail("worker", why, kExitUsage);
  if (Status keys = ResolveKeys(opt); !keys.ok()) {
    return Fail("worker", Who(opt) + ": keys: " + keys.message(), kExitUsage);
  }
  if (opt.datasets.empty()) return Fail("worker", "give at least one --dataset NAME=DIR", kExitUsage);
  std::vector<WorkerDataset> datasets;
  for (const std::string& argument : opt.datasets) {
    StatusOr<WorkerDataset> dataset = LoadWorkerDataset(argument);
    if (!dataset.ok()) return Fail("worker", Who(opt) + ": " + dataset.message());
    datasets.push_back(std::move(*dataset));
  }
  for (const WorkerDataset& dataset : datasets) {
    if (dataset.is_virtual && opt.evaluator.rfind("analytic", 0) != 0) {
      return Fail("worker", "--dataset " + dataset.name + " is virtual (no files): only "
                            "--evaluator analytic can evaluate it", kExitUsage);
    }
  }
  StatusOr<std::unique_ptr<Evaluator>> evaluator = MakeEvaluator(opt.evaluator, opt.cache_dir);
  if (!evaluator.ok()) return Fail("worker", Who(opt) + ": " + evaluator.message());
  if (!opt.service.coordinator_file.empty()) {
    if (Status file = DescribeEndpointFile(opt); !file.ok()) {
      return Fail("worker", Who(opt) + ": " + file.message(), kExitUsage);
    }
  }
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  auto service = std::make_unique<WorkerService>(opt.service, std::move(datasets),
                                                 std::move(*evaluator));
  const WorkerOutcome outcome = service->Run(g_stop);
  spdlog::info("worker stopping after {} evaluation(s)", outcome.evaluations);
  spdlog::default_logger()->flush();
  if (!outcome.status.ok()) {
    std::fflush(stdout);
    Fail("worker", outcome.status.message());
    std::_Exit(kExitFailure);  // an evaluation may still run on the other thread
  }
  if (outcome.hung) {
    std::fflush(stdout);
    Fail("worker", "gave up an evaluation that hung past its time limit; exiting for a restart");
    std::_Exit(kExitHung);
  }
  if (outcome.evaluation_running) {
    std::fflush(stdout);
    std::_Exit(kExitOk);  // the task was handed back; do not wait for the evaluation
  }
  return kExitOk;
}

}  // namespace

void AddWorkerCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<WorkerCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "worker", "Evaluate tasks for a coordinator (one at a time) until SIGTERM");
  cmd->add_option("--coordinator", opt->service.coordinator_endpoint,
                  "the coordinator's worker endpoint")
      ->capture_default_str()
      ->envname("GALIMO_COORDINATOR");
  cmd->add_option("--coordinator-file", opt->service.coordinator_file,
                  "the coordinator's endpoint file (galimo coordinator --endpoint-file), read "
                  "again before every reconnect: its worker endpoint and public key win")
      ->envname("GALIMO_COORDINATOR_FILE");
  cmd->add_option("--secret-key", opt->secret_key,
                  "this worker's CURVE key (NAME.key from galimo keygen), when the coordinator "
                  "uses keys")
      ->envname("GALIMO_SECRET_KEY");
  cmd->add_option("--coordinator-key", opt->coordinator_key,
                  "the coordinator's public key (its NAME.pub)")
      ->envname("GALIMO_COORDINATOR_KEY");
  cmd->add_option("--dataset", opt->datasets,
                  "NAME=DIR: a KITTI odometry root offered as NAME (repeatable); "
                  "NAME=virtual:SEQ=FRAMES,... offers sequences without files (analytic evaluator)")
      ->required();
  cmd->add_option("--cache-dir", opt->cache_dir, "where the limo evaluator caches frontend output")
      ->capture_default_str();
  cmd->add_option("--evaluator", opt->evaluator,
                  "limo (our LIMO pipeline) or analytic[:DELAY_MS] (closed-form test function, "
                  "for testing and benchmarking the service)")
      ->capture_default_str();
  cmd->add_option("--id", opt->service.worker_id, "worker name (default hostname:pid)");
  cmd->add_option("--capacity", opt->service.capacity,
                  "tasks held at once: one evaluates, the others wait (prefetch for very short tasks)")
      ->capture_default_str();
  cmd->add_option("--heartbeat-ms", opt->service.heartbeat_ms,
                  "heartbeat interval until the coordinator sets it [ms]")
      ->capture_default_str();
  cmd->add_option("--reconnect-initial-ms", opt->service.reconnect_initial_ms,
                  "first reconnect back-off [ms]")
      ->capture_default_str();
  cmd->add_option("--reconnect-max-ms", opt->service.reconnect_max_ms,
                  "cap of the reconnect back-off (it doubles from 1 s) [ms]")
      ->capture_default_str();
  cmd->add_option("--stop-grace-s", opt->service.stop_grace_s,
                  "on SIGTERM, finish the task in hand if it takes less than this, else hand it back")
      ->capture_default_str();
  cmd->add_option("--hung-grace-s", opt->service.hung_grace_s,
                  "past a task's time limit, wait this long for the evaluation to stop; then "
                  "report the timeout and exit with code 75 for a restart")
      ->capture_default_str();
  cmd->footer("Exit codes: 0 stopped (SIGTERM/SIGINT: the task in hand is finished within "
              "--stop-grace-s or handed back), 1 rejected or broken, 2 usage, 75 an evaluation "
              "hung (restart the worker).");
  cmd->add_option("--protocol-version", opt->service.protocol_version,
                  "speak another protocol version (tests of the Reject path only)")
      ->group("");
  cmd->callback([opt, &exit_code] { exit_code = RunWorker(*opt); });
}

}  // namespace galimo::cli
