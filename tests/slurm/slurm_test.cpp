// The Slurm and systemd deployment (deploy/slurm/, deploy/systemd/). The cluster tests run a real
// one-node Slurm cluster started and stopped by the test (SlurmLab, root only; skipped with the
// reason elsewhere): deploy/slurm/submit.sh starts the coordinator job and a worker array of 2,
// one array task is scancelled in the middle of an evaluation and requeued, and the job's history
// must equal a local run with the same seed. Traffic stays on this host: the Slurm daemons and the
// coordinator bind this host's addresses (its name resolves to loopback here), the local run
// binds 127.0.0.1. Figures are printed as "[ slurm ] ..." lines.

#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "proto/endpoint_file.hpp"
#include "tests/common/temp_dir.hpp"
#include "tests/common/test_process.hpp"
#include "tests/slurm/slurm_lab.hpp"

namespace galimo::testing {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kSlurmDir = GALIMO_SOURCE_DIR "/deploy/slurm";
const std::string kSystemdDir = GALIMO_SOURCE_DIR "/deploy/systemd";

double SecondsSince(Clock::time_point from) {
  return std::chrono::duration<double>(Clock::now() - from).count();
}

void Figure(const std::string& what, const std::string& value) {
  std::cout << "[ slurm ] " << what << ": " << value << std::endl;
}

std::string FormatSeconds(double s) {
  std::ostringstream out;
  out.precision(3);
  out << s << " s";
  return out.str();
}

void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

std::string Tail(const std::string& text, std::size_t max_chars = 3000) {
  return text.size() <= max_chars ? text : "..." + text.substr(text.size() - max_chars);
}

std::string HostName() {
  char name[256] = {};
  ::gethostname(name, sizeof name - 1);
  const std::string host = name;
  return host.substr(0, host.find('.'));
}

// Prints the end of every log (*.log, *.out) under `dir` when the test has failed so far.
void PrintLogsIfFailed(const fs::path& dir) {
  if (!::testing::Test::HasFailure()) return;
  std::error_code ec;
  for (const auto& entry : fs::recursive_directory_iterator(dir, ec)) {
    const std::string extension = entry.path().extension().string();
    if (extension != ".log" && extension != ".out") continue;
    std::cerr << "----- " << entry.path().string() << " -----\n" << Tail(ReadText(entry.path())) << "\n";
  }
}

// The JSON a command printed, or {"errors": [...]} when it failed or printed no JSON.
json ParseReply(const CommandResult& r) {
  const json doc = json::parse(r.out, nullptr, false);
  if (r.exit_code != 0 || doc.is_discarded()) {
    return {{"errors", {"exit " + std::to_string(r.exit_code) + ": " + r.err + r.out}}};
  }
  return doc;
}

// A job id as the CLI takes it, whether the reply holds it as a number or as text.
std::string JobId(const json& id) { return id.is_string() ? id.get<std::string>() : id.dump(); }

// A field of a worker of `galimo workers --json` (null when the worker is not listed).
template <class T>
T Field(const json& worker, const char* name, T fallback) {
  return worker.is_object() ? worker.value(name, fallback) : fallback;
}

// Running, not a zombie nobody reaped.
bool Alive(pid_t pid) {
  if (::kill(pid, 0) != 0) return false;
  const std::string stat = ReadText("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t paren = stat.rfind(')');
  return paren == std::string::npos || paren + 2 >= stat.size() || stat[paren + 2] != 'Z';
}

bool IsFinished(const json& status) {
  return status.contains("state") && (status["state"] == "done" || status["state"] == "failed" ||
                                      status["state"] == "cancelled");
}

// 80 generated urban frames: an evaluation takes a few seconds, long enough to be interrupted, and
// five generations leave work for the requeued array task. APE, not the KITTI devkit error: 80
// frames hold no devkit segment of 100 m.
constexpr int kGenerations = 5;
const std::string kJobYaml =
    "name: slurm-lab\ndataset: demo\nsequences: [\"04\"]\n"
    "metric: ape_rmse\nfitness: inverse_mean_error\n"
    "ga:\n  population: 4\n  generations: " + std::to_string(kGenerations) +
    "\n  seed: 11\n  elitism: 1\n  seeds: [stock]\n"
    "evaluation:\n  task_timeout_s: 300\n  max_attempts: 5\n";
// A job that outlives the refusal check it runs for (ExpectNodesWithoutTheDataRefused).
const std::string kLongJobYaml =
    "name: slurm-long\ndataset: demo\nsequences: [\"04\"]\n"
    "metric: ape_rmse\nfitness: inverse_mean_error\n"
    "ga:\n  population: 50\n  generations: 50\n  seed: 12\n";

struct DemoData {
  fs::path root, cache, other;  // other: sequence 04 of another drive (another fingerprint)
};

// The sequence, its frontend cache (so workers run backends only), and a short different sequence.
std::optional<DemoData> MakeData(const SlurmLab& lab, const fs::path& dir, std::string* why) {
  DemoData data{dir / "data", dir / "cache", dir / "other"};
  const std::vector<std::vector<std::string>> steps = {
      {GALIMO_BINARY, "synth", "--scenario", "urban", "--sequence", "04", "--frames", "80",
       "--seed", "3", "--out", data.root.string()},
      {GALIMO_BINARY, "frontend", "--dataset", data.root.string(), "--sequence", "04",
       "--cache-dir", data.cache.string()},
      {GALIMO_BINARY, "synth", "--scenario", "urban", "--sequence", "04", "--frames", "4",
       "--seed", "9", "--out", data.other.string()}};
  for (const auto& step : steps) {
    const CommandResult r = RunCommand(step, lab.Env(), 180000);
    if (r.exit_code != 0) {
      *why = Describe(step, r);
      return std::nullopt;
    }
  }
  return data;
}

// Stops a child of this process: SIGTERM, SIGKILL after 10 s.
void StopChild(pid_t pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGTERM);
  if (WaitExit(pid, 10000) < 0) {
    ::kill(pid, SIGKILL);
    WaitExit(pid, 5000);
  }
}

// The reference: the same job on one machine without Slurm (a coordinator on 127.0.0.1, ports the
// OS chooses, no keys, one LIMO worker). It runs beside the Slurm cluster: their histories must
// not depend on the load either.
class LocalRun {
 public:
  LocalRun(const SlurmLab& lab, fs::path dir) : lab_(lab), dir_(std::move(dir)) {}
  ~LocalRun() {
    StopChild(worker_);
    StopChild(coordinator_);
  }

  // Starts the coordinator and the worker and submits the job. False with the reason in *why.
  bool Start(const DemoData& data, const fs::path& job_file, std::string* why) {
    fs::create_directories(dir_);
    coordinator_ = lab_.Spawn(
        {GALIMO_BINARY, "coordinator", "--listen", "tcp://127.0.0.1:*", "--control",
         "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file().string(), "--state-dir",
         (dir_ / "state").string()},
        dir_ / "local-coordinator.log");
    worker_ = lab_.Spawn(
        {GALIMO_BINARY, "worker", "--coordinator-file", endpoint_file().string(), "--dataset",
         "demo=" + data.root.string(), "--cache-dir", data.cache.string(), "--id", "local",
         "--reconnect-max-ms", "1000"},
        dir_ / "local-worker.log");
    if (!WaitFor([&] { return !Control({"status"}).contains("errors"); }, 20000, 200)) {
      *why = "the local coordinator did not come up: " + ReadText(dir_ / "local-coordinator.log");
      return false;
    }
    const json submitted = Control({"submit", job_file.string()});
    if (!submitted.contains("job")) *why = "local submit: " + submitted.dump();
    job_ = submitted.contains("job") ? JobId(submitted["job"]) : "";
    return !job_.empty();
  }

  // Its `galimo results --json` once the job is done (or {"errors": [...]}), and the time taken.
  json Results(int timeout_ms) {
    json status;
    WaitFor([&] { return IsFinished(status = Control({"status", job_})); }, timeout_ms, 250);
    if (!IsFinished(status)) return {{"errors", {"local job unfinished: " + status.dump()}}};
    return Control({"results", job_});
  }

 private:
  fs::path endpoint_file() const { return dir_ / "endpoints"; }
  json Control(std::vector<std::string> argv) const {
    argv.insert(argv.begin(), GALIMO_BINARY);
    argv.insert(argv.end(), {"--json", "--coordinator-file", endpoint_file().string()});
    return ParseReply(RunCommand(argv, {}, 15000));
  }

  const SlurmLab& lab_;
  fs::path dir_;
  pid_t coordinator_ = -1, worker_ = -1;
  std::string job_;
};

// A galimo cluster on the lab, as deploy/slurm/submit.sh makes it, and the test's view of it.
class SlurmCluster {
 public:
  SlurmCluster(const SlurmLab& lab, fs::path shared) : lab_(lab), shared_(std::move(shared)) {}

  // deploy/slurm/submit.sh with `args` and the lab's environment.
  CommandResult Submit(const std::vector<std::string>& args, const EnvVars& extra = {}) const {
    std::vector<std::string> argv = {"bash", kSlurmDir + "/submit.sh"};
    argv.insert(argv.end(), args.begin(), args.end());
    EnvVars env = lab_.Env();
    env.emplace_back("GALIMO_STOP_GRACE_S", "0");
    env.insert(env.end(), extra.begin(), extra.end());
    return RunCommand(argv, env, 240000);
  }

  // The common case: the coordinator job, `workers` array tasks and the job. True once the ids
  // submit.sh printed are known.
  bool Start(int workers, const fs::path& job_file, const DemoData& data, std::string* why) {
    const CommandResult r = Submit({"--workers", std::to_string(workers), "--job",
                                    job_file.string(), "--dataset", "demo=" + data.root.string(),
                                    "--shared", shared_.string(), "--galimo", GALIMO_BINARY,
                                    "--throttle", std::to_string(workers), "--wait", "120"});
    std::cout << r.out;
    std::stringstream lines(r.out);
    for (std::string line; std::getline(lines, line);) {
      const std::size_t colon = line.find(": ");
      if (colon == std::string::npos) continue;
      const std::string key = line.substr(0, colon), value = line.substr(colon + 2);
      if (key == "coordinator job") coordinator_job_ = value;
      if (key == "worker array") array_ = value;
      if (key == "galimo job") job_ = value;
    }
    if (r.exit_code == 0 && !coordinator_job_.empty() && !array_.empty() && !job_.empty()) return true;
    *why = Describe({"submit.sh"}, r);
    return false;
  }

  // A control command with the admin key, through the endpoint file.
  json Control(std::vector<std::string> argv) const {
    argv.insert(argv.begin(), GALIMO_BINARY);
    for (const std::string& a : {std::string("--json"), std::string("--coordinator-file"),
                                 endpoint_file().string(), std::string("--secret-key"),
                                 (shared_ / "keys" / "admin.key").string()}) {
      argv.push_back(a);
    }
    return ParseReply(RunCommand(argv, {}, 15000));
  }

  // The workers the coordinator lists, by name.
  std::map<std::string, json> Workers() const {
    std::map<std::string, json> by_name;
    const json doc = Control({"workers"});
    if (!doc.contains("workers")) return by_name;
    for (const json& w : doc["workers"]) by_name[w.value("id", "")] = w;
    return by_name;
  }

  // Array task `index` as Slurm names it ("ARRAY_INDEX") and as galimo does ("ARRAY_INDEX@HOST").
  std::string Task(int index) const { return array_ + "_" + std::to_string(index); }
  std::string WorkerName(int index) const { return Task(index) + "@" + HostName(); }
  fs::path WorkerLog(const std::string& task) const { return shared_ / "logs" / ("worker-" + task + ".out"); }
  fs::path CoordinatorLog() const { return shared_ / "logs" / ("coordinator-" + coordinator_job_ + ".out"); }
  fs::path endpoint_file() const { return shared_ / "coordinator.endpoints"; }
  const fs::path& shared() const { return shared_; }
  const std::string& coordinator_job() const { return coordinator_job_; }
  const std::string& array() const { return array_; }
  const std::string& job() const { return job_; }

  // One more array task of deploy/slurm/worker.sbatch, as submit.sh would start it, with other
  // worker arguments. Its Slurm name ("JOB_INDEX"), or "" with the reason in *why.
  std::string ExtraWorker(int index, const std::vector<std::string>& args, std::string* why) const {
    std::vector<std::string> argv = {"sbatch", "--parsable", "--export=ALL", "--job-name",
                                     "galimo-worker", "--array=" + std::to_string(index),
                                     "--output", (shared_ / "logs" / "worker-%A_%a.out").string(),
                                     kSlurmDir + "/worker.sbatch"};
    argv.insert(argv.end(), args.begin(), args.end());
    EnvVars env = lab_.Env();
    for (const auto& [name, value] :
         EnvVars{{"GALIMO", GALIMO_BINARY}, {"GALIMO_SHARED", shared_.string()}}) {
      env.emplace_back(name, value);
    }
    const CommandResult r = RunCommand(argv, env, 30000);
    if (r.exit_code != 0) *why = Describe(argv, r);
    std::string id = r.out.substr(0, r.out.find_first_of(";\n"));
    return r.exit_code == 0 ? id + "_" + std::to_string(index) : "";
  }

 private:
  const SlurmLab& lab_;
  fs::path shared_;
  std::string coordinator_job_, array_, job_;
};

// Evaluations in a worker's log, one count per run of the array task (the log is appended to by
// every run; each starts with "(restart N").
std::vector<int> EvaluationsPerRun(const std::string& log) {
  std::vector<int> runs;
  std::stringstream lines(log);
  for (std::string line; std::getline(lines, line);) {
    if (line.find(" (restart ") != std::string::npos && line.rfind("galimo worker ", 0) == 0) {
      runs.push_back(0);
    } else if (line.find("evaluated task") != std::string::npos && !runs.empty()) {
      ++runs.back();
    }
  }
  return runs;
}

// ---------------------------------------------------------------------------------------------
// Parts of the cluster test.

// submit.sh refuses a keys directory with a secret key others may read, before submitting.
void ExpectUnreadableKeysRefused(const SlurmLab& lab, const SlurmCluster& cluster,
                                 const fs::path& job_file, const DemoData& data) {
  const fs::path keys = lab.dir() / "bad-keys";
  for (const std::string name : {"coordinator", "worker", "admin"}) {
    const std::vector<std::string> keygen = {GALIMO_BINARY, "keygen", "--name", name, "--out",
                                             keys.string()};
    ASSERT_EQ(RunCommand(keygen).exit_code, 0);
  }
  ::chmod((keys / "worker.key").c_str(), 0644);
  const CommandResult r = cluster.Submit(
      {"--workers", "2", "--job", job_file.string(), "--dataset", "demo=" + data.root.string(),
       "--shared", (lab.dir() / "bad-shared").string(), "--keys", keys.string(), "--galimo",
       GALIMO_BINARY});
  EXPECT_EQ(r.exit_code, 1) << r.err << r.out;
  EXPECT_NE(r.err.find("keys unreadable: " + (keys / "worker.key").string()), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("chmod 600"), std::string::npos) << r.err;
  EXPECT_EQ(lab.Slurm({"squeue", "--noheader"}).out, "") << "submitted despite the bad key";
}

// Both array tasks joined, as ARRAY_1@HOST and ARRAY_2@HOST; the endpoint file names this host.
void ExpectWorkersJoined(const SlurmCluster& cluster) {
  std::map<std::string, json> workers;
  EXPECT_TRUE(WaitFor([&] {
    workers = cluster.Workers();
    return workers.count(cluster.WorkerName(1)) && workers.count(cluster.WorkerName(2));
  }, 60000, 250)) << cluster.Control({"workers"}).dump();
  const StatusOr<wire::CoordinatorEndpoints> endpoints = wire::ReadEndpointFile(cluster.endpoint_file());
  ASSERT_TRUE(endpoints.ok()) << endpoints.message();
  EXPECT_EQ(endpoints->host, HostName());
  EXPECT_FALSE(endpoints->public_key.empty()) << "the coordinator job runs without keys";
  for (int i = 1; i <= 2; ++i) {
    EXPECT_EQ(Field(workers[cluster.WorkerName(i)], "key", std::string()), "worker");
  }
}

// The array as submit.sh asked for it: a throttle (--throttle, `%K`) and requeue on preemption.
void ExpectArraySettings(const SlurmLab& lab, const SlurmCluster& cluster) {
  const std::string shown = lab.Slurm({"scontrol", "show", "job", cluster.Task(1)}).out;
  EXPECT_NE(shown.find("Requeue=1"), std::string::npos) << shown;
  const std::string array = lab.Slurm({"scontrol", "show", "job", cluster.array()}).out;
  EXPECT_NE(array.find("ArrayTaskThrottle=2"), std::string::npos) << array;
}

// A node without the dataset directory: the array task fails at once and says which task, node
// and directory. A node with other data: the coordinator names the worker and node it refuses.
// That refusal needs a running job; the test's own job may be done by now, so a second, long one
// (`long_job_file`) runs for it and is cancelled once the line is there.
void ExpectNodesWithoutTheDataRefused(const SlurmLab& lab, const SlurmCluster& cluster,
                                      const DemoData& data, const fs::path& long_job_file) {
  std::string why;
  const fs::path missing = cluster.shared() / "not-mounted";
  const std::string lacking = cluster.ExtraWorker(7, {"--dataset", "demo=" + missing.string()}, &why);
  ASSERT_FALSE(lacking.empty()) << why;
  EXPECT_TRUE(WaitFor([&] { return lab.JobState(lacking).empty(); }, 30000, 250));
  const std::string log = ReadText(cluster.WorkerLog(lacking));
  EXPECT_NE(log.find("galimo worker " + lacking + " on node " + HostName() + ": dataset demo: no directory " +
                     (missing / "sequences").string()),
            std::string::npos) << log;

  const json submitted = cluster.Control({"submit", long_job_file.string()});
  ASSERT_TRUE(submitted.contains("job")) << submitted.dump();
  const std::string job = JobId(submitted["job"]);
  const std::string other = cluster.ExtraWorker(8, {"--dataset", "demo=" + data.other.string()}, &why);
  ASSERT_FALSE(other.empty()) << why;
  const std::string refused = "worker " + other + "@" + HostName() + " (key worker) gets no tasks of job " +
                              job + ": fingerprint of sequence 04 is ";
  EXPECT_TRUE(WaitFor([&] { return ReadText(cluster.CoordinatorLog()).find(refused) != std::string::npos; },
                      90000, 250)) << "no line '" << refused << "...' in the coordinator's log";
  lab.Slurm({"scancel", other});
  EXPECT_TRUE(WaitFor([&] { return lab.JobState(other).empty(); }, 30000, 250));
  const json cancelled = cluster.Control({"cancel", job});
  EXPECT_FALSE(cancelled.contains("errors")) << cancelled.dump();
  json status;
  EXPECT_TRUE(WaitFor([&] { return IsFinished(status = cluster.Control({"status", job})); }, 30000, 250))
      << status.dump();
}

struct Interruption {
  std::string victim;             // the array task scancelled ("ARRAY_N")
  std::uint64_t task = 0;         // the galimo task it held
  int attempts = 0;               // scancels until one caught an evaluation in progress
  double handed_back_s = -1;      // scancel -> the coordinator's "handed back" line
  double rerun_s = -1;            // scancel -> the task evaluated on the other array task
  double requeue_running_s = -1;  // scontrol requeue -> the array task running again
  double requeue_joined_s = -1;   // scontrol requeue -> its worker listed by the coordinator
};

// The time of a spdlog line ("[2026-12-16 06:45:38.627] ..."), local time, as the system clock's.
std::optional<std::chrono::system_clock::time_point> LogTime(const std::string& line) {
  std::tm tm{};
  const char* rest = ::strptime(line.c_str(), "[%Y-%m-%d %H:%M:%S", &tm);
  if (rest == nullptr || *rest != '.') return std::nullopt;
  tm.tm_isdst = -1;
  const int ms = std::atoi(rest + 1);
  return std::chrono::system_clock::from_time_t(std::mktime(&tm)) + std::chrono::milliseconds(ms);
}

// The first line of `log` that contains `text`, or "".
std::string LineWith(const std::string& log, const std::string& text) {
  const std::size_t at = log.find(text);
  if (at == std::string::npos) return "";
  const std::size_t begin = log.rfind('\n', at);
  return log.substr(begin == std::string::npos ? 0 : begin + 1, log.find('\n', at) - begin);
}

// A busy array task early in its evaluation (its task appeared at most kFreshS ago, or since the
// previous look) that has finished one already (it counts in its log). Index and task. The job is
// young when this runs (the checks that take time come after the interruption), so one shows up
// within seconds; the handed-back task runs on the other array task once that is free.
std::pair<int, std::uint64_t> PickVictim(const SlurmCluster& cluster) {
  constexpr double kFreshS = 0.9;
  std::map<int, std::pair<std::uint64_t, Clock::time_point>> seen;  // index -> task, when it appeared
  std::map<int, std::uint64_t> previous;                             // index -> task (0: idle)
  const auto start = Clock::now();
  while (SecondsSince(start) < 120) {
    std::map<std::string, json> workers = cluster.Workers();
    std::map<int, std::uint64_t> now;
    for (int i = 1; i <= 2; ++i) {
      const json& w = workers[cluster.WorkerName(i)];
      const bool busy = Field(w, "state", std::string()) == "busy" && w.contains("tasks") &&
                        w["tasks"].size() == 1;
      now[i] = busy ? w["tasks"][0].get<std::uint64_t>() : 0;
      if (previous.count(i) && previous[i] != now[i]) seen[i] = {now[i], Clock::now()};
    }
    for (int i = 1; i <= 2; ++i) {
      const bool appeared = seen.count(i) && seen[i].first == now[i] && now[i] != 0;
      const bool fresh = appeared && (previous[i] != now[i] || SecondsSince(seen[i].second) <= kFreshS);
      const bool done_one = Field(workers[cluster.WorkerName(i)], "tasks_done", 0) >= 1;
      if (fresh && done_one) return {i, now[i]};
    }
    previous = now;
  }
  return {0, 0};
}

// One scancel of a busy array task: true when its worker handed its task back (false when the
// evaluation ended first); the figures of the hand-back in *out.
bool ScancelBusyTask(const SlurmLab& lab, const SlurmCluster& cluster, Interruption* out) {
  const auto [index, task] = PickVictim(cluster);
  if (index == 0) {
    ADD_FAILURE() << "no array task took a task: " << cluster.Control({"workers"}).dump();
    return false;
  }
  out->victim = cluster.Task(index);
  out->task = task;
  ++out->attempts;
  const auto cancelled_wall = std::chrono::system_clock::now();
  EXPECT_EQ(lab.Slurm({"scancel", out->victim}).exit_code, 0);
  const std::string handed_back = "handed back task " + std::to_string(task) + " of job " + cluster.job();
  std::string line;
  WaitFor([&] { return !(line = LineWith(ReadText(cluster.CoordinatorLog()), handed_back)).empty(); },
          10000, 20);
  EXPECT_TRUE(WaitFor([&] { return lab.JobState(out->victim).empty(); }, 30000, 100));
  if (line.empty()) return false;
  if (const auto at = LogTime(line)) {
    out->handed_back_s = std::chrono::duration<double>(*at - cancelled_wall).count();
  }
  // The other array task's log, not the coordinator's worker list: an evaluation of a few
  // seconds can start and end between two looks at the list on a loaded machine.
  const std::string peer = cluster.Task(3 - index);
  const std::string evaluated = "evaluated task " + std::to_string(task) + " attempt ";
  std::string rerun;
  WaitFor([&] { return !(rerun = LineWith(ReadText(cluster.WorkerLog(peer)), evaluated)).empty(); }, 120000, 100);
  if (const auto at = rerun.empty() ? std::nullopt : LogTime(rerun)) {
    out->rerun_s = std::chrono::duration<double>(*at - cancelled_wall).count();
  }
  EXPECT_GE(out->rerun_s, 0) << "task " << task << " never ran on " << peer;
  return true;
}

// `scontrol requeue` of the cancelled array task (scancel itself is final in Slurm): it runs again
// after the credential lifetime and its worker joins again under the same name.
void Requeue(const SlurmLab& lab, const SlurmCluster& cluster, Interruption* out) {
  const std::string states =
      lab.Slurm({"squeue", "--noheader", "--states=all", "--jobs", out->victim, "--format", "%T"}).out;
  EXPECT_EQ(states, "CANCELLED\n") << out->victim;
  const auto requeued = Clock::now();
  const CommandResult r = lab.Slurm({"scontrol", "requeue", out->victim});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (WaitFor([&] { return lab.JobState(out->victim) == "RUNNING"; }, 120000, 100)) {
    out->requeue_running_s = SecondsSince(requeued);
  }
  const std::string name = out->victim + "@" + HostName();
  if (WaitFor([&] { return cluster.Workers().count(name) > 0; }, 60000, 100)) {
    out->requeue_joined_s = SecondsSince(requeued);
  }
  EXPECT_GE(out->requeue_joined_s, 0) << out->victim << " did not come back";
}

// scancel of a busy array task: its worker hands the task back and says goodbye, the coordinator
// re-queues it at once and the other array task gets it. Again (after a requeue) when the
// evaluation ended before the signal, up to three times.
Interruption ScancelAndRequeue(const SlurmLab& lab, const SlurmCluster& cluster) {
  Interruption out;
  bool handed_back = false;
  while (!handed_back && out.attempts < 3 && !::testing::Test::HasFailure()) {
    handed_back = ScancelBusyTask(lab, cluster, &out);
    Requeue(lab, cluster, &out);
  }
  EXPECT_TRUE(handed_back) << "three scancels, and no evaluation was caught in progress";
  return out;
}

// What the scancelled worker and the coordinator logged about the interruption.
void ExpectHandedBack(const SlurmCluster& cluster, const Interruption& interruption) {
  const std::string worker_log = ReadText(cluster.WorkerLog(interruption.victim));
  EXPECT_NE(worker_log.find("stopping: finishing the task in hand"), std::string::npos) << worker_log;
  EXPECT_NE(worker_log.find("galimo worker " + interruption.victim + "@" + HostName() +
                            ": stopped by a signal (exit 0)"),
            std::string::npos) << worker_log;
  const std::string coordinator_log = ReadText(cluster.CoordinatorLog());
  EXPECT_NE(coordinator_log.find("handed back task " + std::to_string(interruption.task) + " of job " +
                                 cluster.job() + ": worker stopping"),
            std::string::npos) << Tail(coordinator_log);
}

// Workers first (they hand back nothing: the job is done), then the coordinator, which removes
// its endpoint file on the way out.
void StopCluster(const SlurmLab& lab, const SlurmCluster& cluster) {
  EXPECT_EQ(lab.Slurm({"scancel", cluster.array()}).exit_code, 0);
  EXPECT_TRUE(WaitFor([&] { return lab.JobState(cluster.array()).empty(); }, 30000, 100));
  EXPECT_EQ(lab.Slurm({"scancel", cluster.coordinator_job()}).exit_code, 0);
  EXPECT_TRUE(WaitFor([&] { return lab.JobState(cluster.coordinator_job()).empty(); }, 30000, 100));
  EXPECT_TRUE(WaitFor([&] { return !fs::exists(cluster.endpoint_file()); }, 10000, 100))
      << "the coordinator left its endpoint file behind";
  EXPECT_NE(ReadText(cluster.CoordinatorLog()).find("stopped"), std::string::npos);
}

// The job through Slurm: the same history as the local run, every evaluation accounted for.
void ExpectEqualToLocal(const json& results, const json& local) {
  ASSERT_TRUE(results.contains("history")) << results.dump();
  EXPECT_EQ(results["state"], "done");
  EXPECT_EQ(results["history"], local["history"]);
  EXPECT_EQ(results["best"]["chromosome"], local["best"]["chromosome"]);
  EXPECT_EQ(results["evaluations"]["failed"], 0);
  EXPECT_EQ(results["evaluations"]["unique"], local["evaluations"]["unique"]);
}

// The local run finished with a real history (a fitness above 0: equal histories then mean equal
// evaluations, not equal failures).
void ExpectUsableLocal(const json& local) {
  ASSERT_TRUE(local.contains("history")) << local.dump();
  ASSERT_EQ(local["state"], "done");
  ASSERT_EQ(local["history"].size(), static_cast<std::size_t>(kGenerations)) << local.dump();
  ASSERT_GT(local["history"].back()["best_fitness"].get<double>(), 0) << local.dump();
}

void ReportEvaluations(const SlurmCluster& cluster, const json& results) {
  int total = 0;
  for (int i = 1; i <= 2; ++i) {
    const std::string task = cluster.Task(i);
    const std::vector<int> runs = EvaluationsPerRun(ReadText(cluster.WorkerLog(task)));
    std::string text;
    int sum = 0;
    for (std::size_t r = 0; r < runs.size(); ++r) {
      text += (r ? ", " : "") + std::string("run ") + std::to_string(r + 1) + ": " + std::to_string(runs[r]);
      sum += runs[r];
    }
    total += sum;
    Figure("evaluations of array task " + task, std::to_string(sum) + " (" + text + ")");
    EXPECT_GT(sum, 0) << task << " evaluated nothing";
  }
  // Every unit evaluated once: the handed-back one was stopped, not finished, by its first worker.
  EXPECT_EQ(total, results["evaluations"]["unique"].get<int>() + results["evaluations"]["failed"].get<int>());
}

void ReportInterruption(const Interruption& interruption) {
  const std::string victim = interruption.victim;
  Figure("scancels of a busy array task until one caught an evaluation", std::to_string(interruption.attempts));
  Figure("scancel " + victim + " to the coordinator's 'handed back task " +
             std::to_string(interruption.task) + "'", FormatSeconds(interruption.handed_back_s));
  Figure("scancel " + victim + " to that task evaluated on the other array task",
         FormatSeconds(interruption.rerun_s));
  Figure("scontrol requeue " + victim + " to RUNNING again", FormatSeconds(interruption.requeue_running_s));
  Figure("scontrol requeue " + victim + " to its worker joined again",
         FormatSeconds(interruption.requeue_joined_s));
}

// The cluster part, with everything in the lab's directory (removed with it).
void RunClusterJob(const SlurmLab& lab, Clock::time_point started) {
  const fs::path shared = lab.dir() / "shared";
  std::string why;
  const std::optional<DemoData> data = MakeData(lab, shared, &why);
  ASSERT_TRUE(data) << why;
  const fs::path job_file = lab.dir() / "job.yaml";
  WriteText(job_file, kJobYaml);
  Figure("synth + frontend cache", FormatSeconds(SecondsSince(started)));
  SlurmCluster cluster(lab, shared);
  ASSERT_NO_FATAL_FAILURE(ExpectUnreadableKeysRefused(lab, cluster, job_file, *data));
  LocalRun local(lab, lab.dir() / "local");
  ASSERT_TRUE(local.Start(*data, job_file, &why)) << why;
  const auto phase = Clock::now();
  ASSERT_TRUE(cluster.Start(2, job_file, *data, &why)) << why;
  ASSERT_NO_FATAL_FAILURE(ExpectWorkersJoined(cluster));
  Figure("submit.sh to both array tasks joined", FormatSeconds(SecondsSince(phase)));
  ExpectArraySettings(lab, cluster);
  const Interruption interruption = ScancelAndRequeue(lab, cluster);
  ReportInterruption(interruption);
  json status;
  ASSERT_TRUE(WaitFor([&] { return IsFinished(status = cluster.Control({"status", cluster.job()})); },
                      300000, 250)) << status.dump();
  Figure("Slurm run (submit.sh to job done)", FormatSeconds(SecondsSince(phase)));
  const json reference = local.Results(300000);
  Figure("local run beside it (127.0.0.1, one worker; start to done)", FormatSeconds(SecondsSince(phase)));
  ASSERT_NO_FATAL_FAILURE(ExpectUsableLocal(reference));
  const json results = cluster.Control({"results", cluster.job()});
  ASSERT_NO_FATAL_FAILURE(ExpectEqualToLocal(results, reference));
  Figure("evaluations", results["evaluations"].dump());
  ExpectHandedBack(cluster, interruption);
  ReportEvaluations(cluster, results);
  const fs::path long_job_file = lab.dir() / "long-job.yaml";
  WriteText(long_job_file, kLongJobYaml);
  ASSERT_NO_FATAL_FAILURE(ExpectNodesWithoutTheDataRefused(lab, cluster, *data, long_job_file));
  StopCluster(lab, cluster);
}

std::string SkipReason() {
  const std::string why = SlurmLab::Unavailable();
  return why.empty() ? "" : "no Slurm lab here: " + why;
}

TEST(SlurmCluster, JobWithAScancelledAndRequeuedWorkerEqualsALocalRun) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  const auto started = Clock::now();
  std::string why;
  std::unique_ptr<SlurmLab> lab = SlurmLab::Start(&why);
  ASSERT_NE(lab, nullptr) << why;
  Figure("lab up (munged, slurmctld, slurmd; " + std::to_string(lab->cpus()) + " CPUs)",
         FormatSeconds(SecondsSince(started)));
  const fs::path dir = lab->dir();
  RunClusterJob(*lab, started);
  PrintLogsIfFailed(dir);
  lab.reset();
  EXPECT_FALSE(fs::exists(dir)) << dir << " left behind";
  EXPECT_TRUE(SlurmLab::Processes(dir).empty()) << "processes of the lab left behind";
  Figure("wall time of the test", FormatSeconds(SecondsSince(started)));
}

// The lab's promise when the test process dies without its destructor (SIGKILL here; a ctest
// timeout is the same): daemons, jobs and the directory go all the same.
TEST(SlurmLab, AKilledTestProcessLeavesNothingBehind) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  // What the killed child leaves (its guardian, daemons) is re-parented here and reaped below.
  ::prctl(PR_SET_CHILD_SUBREAPER, 1);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // a test process: a lab with a running job, then it waits to be killed
    ::close(ready[0]);
    std::string why;
    std::unique_ptr<SlurmLab> lab = SlurmLab::Start(&why);
    if (!lab) std::_Exit(3);
    lab->Slurm({"sbatch", "--job-name", "sleeper", "--output", "/dev/null", "--wrap", "sleep 300"});
    if (!WaitFor([&] { return lab->JobState("1") == "RUNNING"; }, 30000, 100)) std::_Exit(4);
    const std::string dir = lab->dir().string() + "\n";
    [[maybe_unused]] const ssize_t written = ::write(ready[1], dir.data(), dir.size());
    while (true) ::pause();
  }
  ::close(ready[1]);
  std::string dir;
  char c = 0;
  while (::read(ready[0], &c, 1) == 1 && c != '\n') dir += c;
  ::close(ready[0]);
  std::vector<pid_t> running = dir.empty() ? std::vector<pid_t>{} : SlurmLab::Processes(dir);
  ::kill(child, SIGKILL);
  const int code = WaitExit(child, 10000);
  ASSERT_FALSE(dir.empty()) << "the child's lab did not come up (exit " << code << ")";
  EXPECT_GE(running.size(), 4u) << "munged, slurmctld, slurmd and the job were not all running";
  EXPECT_TRUE(WaitFor([&] { return !fs::exists(dir) && SlurmLab::Processes(dir).empty(); }, 60000, 200))
      << dir << " or its processes outlived the killed test process";
  for (pid_t pid : running) EXPECT_FALSE(Alive(pid)) << "pid " << pid << " still runs";
  WaitFor([] { return ::waitpid(-1, nullptr, WNOHANG) < 0 && errno == ECHILD; }, 10000, 50);
  ::prctl(PR_SET_CHILD_SUBREAPER, 0);
}

// ---------------------------------------------------------------------------------------------
// Failure messages without a cluster.

// submit.sh on a machine without Slurm's commands, and with a controller nobody runs.
TEST(SlurmSubmit, SaysWhenSlurmIsNotReachable) {
  TempDir dir;
  WriteText(dir.path() / "job.yaml", kJobYaml);
  fs::create_directories(dir.path() / "data" / "sequences");
  const std::vector<std::string> argv = {
      "bash", kSlurmDir + "/submit.sh", "--workers", "2", "--job", (dir.path() / "job.yaml").string(),
      "--dataset", "demo=" + (dir.path() / "data").string(), "--shared",
      (dir.path() / "shared").string(), "--galimo", GALIMO_BINARY};
  // PATH with what the script needs before it looks for Slurm, and no Slurm.
  const fs::path bin = dir.path() / "bin";
  fs::create_directories(bin);
  for (const char* tool : {"dirname", "sed", "head", "tr", "id"}) {
    fs::create_symlink(fs::path("/usr/bin") / tool, bin / tool);
  }
  std::vector<std::string> without_slurm = argv;
  without_slurm[0] = "/bin/bash";
  CommandResult r = RunCommand(without_slurm, {{"PATH", bin.string()}}, 30000);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("Slurm not reachable: no sbatch in PATH"), std::string::npos) << r.err;

  if (::access("/usr/bin/squeue", X_OK) != 0) GTEST_SKIP() << "no squeue here: the rest needs Slurm's client";
  const fs::path conf = dir.path() / "slurm.conf";
  WriteText(conf, "ClusterName=nobody\nSlurmctldHost=" + HostName() + "\nSlurmctldPort=1\n"
                  "AuthType=auth/munge\nAuthInfo=socket=" + (dir.path() / "no-munge.socket").string() +
                  "\nNodeName=" + HostName() + " CPUs=1\nPartitionName=p Nodes=" + HostName() + "\n");
  const auto started = Clock::now();
  r = RunCommand(argv, {{"SLURM_CONF", conf.string()}}, 120000);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("Slurm not reachable: `squeue --user "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("SLURM_CONF=" + conf.string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "shared")) << "made files before it knew Slurm was there";
  Figure("submit.sh with no Slurm controller: failed after", FormatSeconds(SecondsSince(started)));
}

// The first lines of `galimo worker --coordinator-file FILE` (it keeps waiting, killed here).
std::string WorkerFirstLines(const fs::path& dir, const fs::path& file, const std::string& expect) {
  const fs::path log = dir / ("worker-" + file.filename().string() + ".log");
  const pid_t pid = Spawn({GALIMO_BINARY, "worker", "--coordinator-file", file.string(), "--dataset",
                           "demo=" + (dir / "data").string(), "--evaluator", "analytic", "--id", "w1"},
                          log.string());
  WaitFor([&] { return ReadText(log).find(expect) != std::string::npos; }, 10000, 50);
  ::kill(pid, SIGKILL);
  WaitExit(pid, 5000);
  return ReadText(log);
}

TEST(SlurmWorker, SaysWhenTheEndpointFileIsMissingOrStale) {
  TempDir dir;
  const std::vector<std::string> synth = {GALIMO_BINARY, "synth", "--frames", "2", "--sequence",
                                          "04", "--out", (dir.path() / "data").string()};
  ASSERT_EQ(RunCommand(synth).exit_code, 0);
  const std::string host = HostName();
  const fs::path missing = dir.path() / "missing.endpoints";
  std::string log = WorkerFirstLines(dir.path(), missing, "does not exist");
  EXPECT_NE(log.find("worker w1 on host "), std::string::npos) << log;
  EXPECT_NE(log.find("endpoint file " + missing.string() + " does not exist (yet)"), std::string::npos) << log;

  const pid_t dead = ::fork();  // a pid that ran here and no longer does: a killed coordinator's
  if (dead == 0) std::_Exit(0);
  ASSERT_EQ(WaitExit(dead, 5000), 0);
  const fs::path stale = dir.path() / "stale.endpoints";
  WriteText(stale, "worker=tcp://127.0.0.1:9\ncontrol=tcp://127.0.0.1:9\nhost=" + host +
                       "\npid=" + std::to_string(dead) + "\n");
  log = WorkerFirstLines(dir.path(), stale, "is stale");
  EXPECT_NE(log.find("endpoint file " + stale.string() + " is stale: it names tcp://127.0.0.1:9 of "
                     "coordinator pid " + std::to_string(dead) + " on " + host),
            std::string::npos) << log;

  const fs::path elsewhere = dir.path() / "elsewhere.endpoints";
  WriteText(elsewhere, "worker=tcp://127.0.0.1:9\ncontrol=tcp://127.0.0.1:9\nhost=node-far-away\npid=1\n");
  log = WorkerFirstLines(dir.path(), elsewhere, "names tcp://");
  EXPECT_NE(log.find("names tcp://127.0.0.1:9 (coordinator pid 1 on node-far-away"), std::string::npos) << log;
  EXPECT_NE(log.find("the file is stale"), std::string::npos) << log;
}

// ---------------------------------------------------------------------------------------------
// systemd units.

std::string SystemdAnalyze() {
  for (const char* path : {"/usr/bin/systemd-analyze", "/bin/systemd-analyze"}) {
    if (::access(path, X_OK) == 0) return path;
  }
  return "";
}

// `systemd-analyze verify --root ROOT UNITS`: ROOT holds the system's own units, the galimo
// binary where the units expect it (/usr/local/bin/galimo, as install.sh puts it) and `units` in
// /etc/systemd/system. Its exit code and everything it printed.
CommandResult VerifyUnits(const fs::path& root, const std::map<std::string, std::string>& units) {
  fs::create_directories(root / "usr/local/bin");
  fs::create_directories(root / "etc/systemd/system");
  fs::create_directories(root / "usr/lib/systemd");
  std::error_code ec;
  fs::copy("/usr/lib/systemd/system", root / "usr/lib/systemd/system",
           fs::copy_options::recursive | fs::copy_options::copy_symlinks | fs::copy_options::skip_existing, ec);
  fs::copy_file(GALIMO_BINARY, root / "usr/local/bin/galimo", fs::copy_options::skip_existing, ec);
  std::vector<std::string> argv = {SystemdAnalyze(), "verify", "--root=" + root.string()};
  for (const auto& [name, text] : units) {
    WriteText(root / "etc/systemd/system" / name, text);
    argv.push_back(name);
  }
  argv.emplace_back("galimo-worker@3.service");  // an instance of the template, too
  CommandResult r = RunCommand(argv, {}, 60000);
  r.out += r.err;
  return r;
}

TEST(SystemdUnits, VerifyCleanAndTheirSettingsAreDocumented) {
  if (SystemdAnalyze().empty()) GTEST_SKIP() << "no systemd-analyze here (Debian package systemd)";
  if (RunCommand({SystemdAnalyze(), "--version"}).exit_code != 0) {
    GTEST_SKIP() << "systemd-analyze does not run here: " << RunCommand({SystemdAnalyze(), "--version"}).err;
  }
  TempDir dir;
  std::map<std::string, std::string> units;
  for (const char* name : {"galimo-coordinator.service", "galimo-worker@.service"}) {
    units[name] = ReadText(kSystemdDir + "/" + name);
    ASSERT_FALSE(units[name].empty()) << name;
  }
  const CommandResult clean = VerifyUnits(dir.path() / "root", units);
  EXPECT_EQ(clean.exit_code, 0) << clean.out;
  EXPECT_EQ(clean.out, "") << "systemd-analyze verify is not clean";

  // The check can fail: a misspelt directive is reported.
  std::map<std::string, std::string> broken = units;
  std::string& text = broken["galimo-coordinator.service"];
  text.replace(text.find("\nRestart="), 9, "\nRestartt=");
  const CommandResult bad = VerifyUnits(dir.path() / "broken-root", broken);
  EXPECT_NE(bad.out.find("Restartt"), std::string::npos) << bad.out;

  // Every setting the units read is explained in the environment file's example.
  const std::string example = ReadText(kSystemdDir + "/galimo.env.example");
  for (const auto& [name, text] : units) {
    for (std::size_t at = text.find("GALIMO_"); at != std::string::npos; at = text.find("GALIMO_", at + 1)) {
      const std::size_t end = text.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZ_", at);
      const std::string variable = text.substr(at, end - at);
      EXPECT_NE(example.find(variable + "="), std::string::npos) << name << " reads " << variable;
    }
  }
}

}  // namespace
}  // namespace galimo::testing
