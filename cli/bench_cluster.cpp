// The benchmarks' local cluster: see bench_cluster.hpp.

#include "cli/bench_cluster.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string_view>

#include "proto/endpoint_file.hpp"
#include "worker/service/analytic_evaluator.hpp"
#include "worker/service/worker_service.hpp"

extern char** environ;

namespace galimo::cli {
namespace {

using nlohmann::json;
using BenchClock = std::chrono::steady_clock;

// Starts /proc/self/exe with `args` (argv[0] = "galimo", SPDLOG_LEVEL=warn), its stdout and
// stderr into `log`; the child's pid, or -1. posix_spawn: safe in this process, which has threads.
pid_t SpawnSelf(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> env = {"SPDLOG_LEVEL=warn"};
  for (char** e = environ; *e; ++e) {
    if (std::string_view(*e).rfind("SPDLOG_LEVEL=", 0) != 0) env.emplace_back(*e);
  }
  std::vector<char*> argv, envp;
  static char name[] = "galimo";
  argv.push_back(name);
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (std::string& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (::posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), envp.data()) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

// SIGINT / SIGTERM while a cluster runs: the job poll ends, and the destructor stops the children.
std::atomic<int> g_interrupted{0};
extern "C" void Interrupt(int signal_number) { g_interrupted.store(signal_number); }

void Stop(pid_t pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGTERM);
  ::waitpid(pid, nullptr, 0);
}

}  // namespace

std::string VirtualDataset(int sequences) {
  std::string spec = "bench=virtual:";
  for (int s = 0; s < sequences; ++s) {
    spec += (s ? "," : "") + std::string("s") + std::to_string(s) + "=" + std::to_string(100 + 10 * s);
  }
  return spec;
}

std::string BenchJobYaml(int population, int generations, int sequences) {
  std::string yaml = "name: bench\ndataset: bench\nsequences: [";
  for (int s = 0; s < sequences; ++s) yaml += (s ? ", " : "") + std::string("s") + std::to_string(s);
  return yaml + "]\nga:\n  population: " + std::to_string(population) + "\n  generations: " +
         std::to_string(generations) + "\n  seed: 3\n  elitism: 1\n";
}

BenchCluster::BenchCluster(const BenchClusterOptions& options) {
  dir_ = std::filesystem::temp_directory_path() / ("galimo-bench-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
  struct sigaction action {};
  action.sa_handler = Interrupt;
  for (int k = 0; k < 2; ++k) sigaction(k == 0 ? SIGINT : SIGTERM, &action, &previous_[k]);
  if (options.curve) MakeKeys();
  StartCoordinator();
  if (!started()) return;
  StartWorkerThreads(options);
  StartWorkerProcesses(options);
}

BenchCluster::~BenchCluster() {
  stop_ = true;
  for (std::thread& t : threads_) t.join();
  for (pid_t pid : worker_pids_) ::kill(pid, SIGTERM);
  for (pid_t pid : worker_pids_) ::waitpid(pid, nullptr, 0);
  Stop(pid_);
  std::filesystem::remove_all(dir_);
  for (int k = 0; k < 2; ++k) sigaction(k == 0 ? SIGINT : SIGTERM, &previous_[k], nullptr);
}

void BenchCluster::StartWorkerThreads(const BenchClusterOptions& options) {
  for (int i = 0; i < options.analytic_threads; ++i) {
    threads_.emplace_back([this, i, options] {
      WorkerOptions worker;
      worker.coordinator_endpoint = worker_endpoint_;
      worker.worker_id = "bench-" + std::to_string(i);
      worker.capacity = options.analytic_capacity;
      if (worker_key_) worker.keys = wire::CurveClientKeys{*worker_key_, public_key_};
      WorkerService service(worker, {*LoadWorkerDataset(options.analytic_dataset)},
                            std::make_unique<AnalyticEvaluator>(
                                AnalyticEvaluatorOptions{options.analytic_delay_ms}),
                            &context_);
      service.Run(stop_);
    });
  }
}

void BenchCluster::StartWorkerProcesses(const BenchClusterOptions& options) {
  for (int i = 0; i < options.worker_processes; ++i) {
    std::vector<std::string> args = {"worker", "--coordinator-file", (dir_ / "endpoints").string(),
                                     "--id", "bench-worker-" + std::to_string(i + 1)};
    if (worker_key_) {
      args.insert(args.end(), {"--secret-key", (dir_ / "keys" / "bench-worker.key").string()});
    }
    args.insert(args.end(), options.worker_args.begin(), options.worker_args.end());
    const pid_t pid = SpawnSelf(args, (dir_ / ("worker-" + std::to_string(i + 1) + ".log")).string());
    if (pid > 0) worker_pids_.push_back(pid);
  }
}

bool BenchCluster::WaitWorkers(int n, double timeout_s) {
  const auto deadline = BenchClock::now() + std::chrono::duration<double>(timeout_s);
  while (BenchClock::now() < deadline) {
    wire::ControlRequest request;
    request.mutable_workers();
    StatusOr<json> reply = Call(request, 1000);
    if (reply.ok() && int((*reply)["workers"].size()) == n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

StatusOr<json> BenchCluster::Call(const wire::ControlRequest& request, int timeout_ms) {
  ResolvedControl target{control_, std::nullopt};
  if (admin_key_) target.keys = wire::CurveClientKeys{*admin_key_, public_key_};
  StatusOr<wire::ControlReply> reply = CallCoordinator(target, request, timeout_ms);
  if (!reply.ok()) return reply.status();
  if (!reply->ok()) return Status::Error(reply->errors(0));
  return reply->json().empty() ? json{{"job", reply->job_id()}} : json::parse(reply->json());
}

double BenchCluster::PeakRssMb() const {
  std::ifstream status("/proc/" + std::to_string(pid_) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return -1.0;
}

double BenchCluster::CpuSeconds() const {
  std::ifstream stat("/proc/" + std::to_string(pid_) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string field;
  double ticks = 0.0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14 || i == 15) ticks += std::stod(field);
  }
  return ticks / double(::sysconf(_SC_CLK_TCK));
}

// A coordinator key, one worker key all workers share, and an admin key.
void BenchCluster::MakeKeys() {
  for (const char* sub : {"workers", "admins"}) std::filesystem::create_directories(dir_ / "keys" / sub);
  for (const auto& [name, admitted] : {std::pair{"coordinator", ""}, std::pair{"bench-worker", "workers"},
                                       std::pair{"bench-admin", "admins"}}) {
    const StatusOr<wire::CurveKey> key = wire::GenerateCurveKey(name);
    if (!key.ok() || !wire::WriteCurveKey(dir_ / "keys", *key).ok()) continue;
    if (*admitted) {
      std::filesystem::rename(dir_ / "keys" / (std::string(name) + ".pub"),
                              dir_ / "keys" / admitted / (std::string(name) + ".pub"));
    }
  }
  coordinator_key_ = (dir_ / "keys" / "coordinator.key").string();
  const StatusOr<wire::CurveKey> worker = wire::ReadSecretKey(dir_ / "keys" / "bench-worker.key");
  const StatusOr<wire::CurveKey> admin = wire::ReadSecretKey(dir_ / "keys" / "bench-admin.key");
  if (worker.ok()) worker_key_ = *worker;
  if (admin.ok()) admin_key_ = *admin;
}

void BenchCluster::StartCoordinator() {
  const std::string endpoint_file = (dir_ / "endpoints").string();
  std::vector<std::string> args = {"coordinator", "--listen", "tcp://127.0.0.1:*", "--control",
                                   "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file,
                                   "--state-dir", (dir_ / "state").string()};
  if (!coordinator_key_.empty()) {
    args.insert(args.end(), {"--secret-key", coordinator_key_, "--worker-keys",
                             (dir_ / "keys" / "workers").string(), "--admin-keys",
                             (dir_ / "keys" / "admins").string()});
  }
  pid_ = SpawnSelf(args, (dir_ / "coordinator.log").string());
  // The ports the OS chose, from the coordinator's endpoint file.
  for (int i = 0; i < 400 && worker_endpoint_.empty(); ++i) {
    const StatusOr<wire::CoordinatorEndpoints> published = wire::ReadEndpointFile(endpoint_file);
    if (published.ok() && published->pid == pid_) {
      worker_endpoint_ = published->worker;
      control_ = published->control;
      public_key_ = published->public_key;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
  }
}

StatusOr<BenchJobRun> RunBenchJob(BenchCluster& cluster, const std::string& yaml, int poll_ms,
                                  const std::function<void(const json&)>& on_status) {
  wire::ControlRequest submit;
  submit.mutable_submit()->set_yaml(yaml);
  const auto start = BenchClock::now();
  StatusOr<json> submitted = cluster.Call(submit);
  if (!submitted.ok()) return submitted.status();
  BenchJobRun run;
  run.job = (*submitted)["job"].get<std::string>();
  run.generation_done_s = {0.0};
  while (true) {
    wire::ControlRequest status;
    status.mutable_status()->set_job_id(run.job);
    StatusOr<json> s = cluster.Call(status);
    if (!s.ok()) return s.status();
    if (g_interrupted.load()) return Status::Error("interrupted by signal " + std::to_string(g_interrupted.load()));
    if (on_status) on_status(*s);
    const double now_s = std::chrono::duration<double>(BenchClock::now() - start).count();
    while (int(run.generation_done_s.size()) <= (*s)["generation"].get<int>()) {
      run.generation_done_s.push_back(now_s);
    }
    if ((*s)["state"] == "done") {
      run.elapsed_s = now_s;
      return run;
    }
    if ((*s)["state"] != "running" && (*s)["state"] != "queued") {
      return Status::Error("bench job ended " + (*s)["state"].get<std::string>());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

}  // namespace galimo::cli
