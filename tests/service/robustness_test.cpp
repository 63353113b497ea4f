// One broken node among many, coordinators restarted under load, a second coordinator, a full
// disk, a flood of control requests, a hung evaluation: each ends in a clear state, and the jobs'
// histories are exactly the reference's.

#include <sys/mount.h>

#include <condition_variable>
#include <mutex>

#include <gtest/gtest.h>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "coordinator/service/coordinator.hpp"
#include "proto/wire.hpp"
#include "tests/service/cluster_util.hpp"
#include "worker/limo/limo_evaluator.hpp"
#include "worker/service/worker_service.hpp"

namespace galimo::testing {
namespace {

std::int64_t Service(const Cluster& cluster, const char* counter) {
  const json all = Status(cluster.control(), "");
  return all.contains("service") ? all["service"][counter].get<std::int64_t>() : -1;
}

// A worker whose frontend cache cannot be created fails every task in milliseconds, for machine
// reasons; beside a healthy one it is quarantined, none of its failures becomes a fitness, and
// the history equals the in-process run of our LIMO.
TEST(Robustness, ABrokenWorkerBesideAHealthyOneIsQuarantinedAndChangesNothing) {
  Cluster cluster("broken-node");
  const std::string data = (cluster.dir() / "data").string();
  const std::string synth = std::string(GALIMO_BINARY) +
                            " synth --scenario urban --sequence 04 --frames 20 --seed 3 --out " +
                            data + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(synth.c_str()), 0) << synth;
  const std::string yaml = "name: broken\ndataset: synth\nsequences: ['04']\nmetric: ape_rmse\n"
                           "ga:\n  population: 5\n  generations: 2\n  seed: 9\n  seeds: [stock]\n"
                           "evaluation:\n  task_timeout_s: 120\n  max_attempts: 2\n";
  LimoEvaluatorOptions options;
  options.cache_dir = cluster.dir() / "reference-cache";
  LimoEvaluator reference_evaluator(options);
  const ReferenceRun reference = InProcessRun(yaml, [&](const LimoParams& params, const std::string& s) {
    return reference_evaluator.Evaluate({"synth", data, s, params}, {}).ape_rmse_m;
  });
  cluster.StartCoordinator();
  cluster.StartWorkerWith("broken", {"--dataset", "synth=" + data, "--evaluator", "limo",
                                     "--cache-dir", "/proc/galimo-no-cache-here"});
  cluster.StartWorkerWith("healthy", {"--dataset", "synth=" + data, "--evaluator", "limo",
                                      "--cache-dir", (cluster.dir() / "cache").string()});
  const std::string job = Submit(cluster.control(), yaml);
  EXPECT_EQ(cluster.WaitDone(job, 150000)["state"], "done");
  const json results = Results(cluster.control(), job);
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
  EXPECT_GE(Service(cluster, "machine_failures"), 1);
  const std::string broken_log = ReadText(cluster.Log("broken"));
  EXPECT_NE(broken_log.find("-> error:"), std::string::npos) << broken_log;
  EXPECT_EQ(broken_log.find("-> ok"), std::string::npos);
  const json workers = Workers(cluster.control());
  for (const json& w : workers["workers"]) {
    if (w["id"] != "broken") continue;
    ASSERT_FALSE(w["last_failure"].is_null()) << w.dump();
    EXPECT_NE(w["last_failure"].get<std::string>().find("/proc/galimo-no-cache-here"), std::string::npos);
  }
}

// Both workers are busy with long evaluations when the coordinator is killed; the restarted one
// (same state dir and ports) lets them keep their tasks: every evaluation runs exactly once, and
// the history is the reference's.
TEST(Robustness, BusyWorkersKeepTheirTasksAcrossACoordinatorRestart) {
  const std::string yaml = "name: restart\ndataset: kitti\nsequences: ['04']\n"
                           "ga:\n  population: 4\n  generations: 3\n  seed: 21\n"
                           "evaluation:\n  task_timeout_s: 60\n  max_attempts: 3\n";
  const ReferenceRun reference = InProcessRun(yaml);
  Cluster cluster("busy-restart");
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 1500);
  cluster.StartWorker("w2", 1500);
  const std::string job = Submit(cluster.control(), yaml);
  ASSERT_TRUE(WaitFor([&] { return cluster.WorkerBusy("w1") && cluster.WorkerBusy("w2"); }, 15000));
  cluster.Signal(cluster.coordinator(), SIGKILL);
  cluster.StartCoordinator();
  EXPECT_EQ(cluster.WaitDone(job, 60000)["state"], "done");
  const json results = Results(cluster.control(), job);
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
  EXPECT_GE(Service(cluster, "adopted_tasks"), 2);
  EXPECT_EQ(cluster.Evaluations("w1") + cluster.Evaluations("w2"), int(reference.distinct_evaluations));
  for (const char* w : {"w1", "w2"}) {
    EXPECT_NE(ReadText(cluster.Log(w)).find("the coordinator keeps task"), std::string::npos) << w;
  }
}

TEST(Robustness, ASecondCoordinatorOnTheSameStateDirIsRefusedNamingTheHolder) {
  Cluster cluster("second-coordinator");
  const pid_t first = cluster.StartCoordinator();
  const pid_t second = cluster.Start({GALIMO_BINARY, "coordinator", "--listen", "tcp://127.0.0.1:*",
                                      "--control", "tcp://127.0.0.1:*", "--state-dir",
                                      cluster.state_dir()},
                                     "second");
  EXPECT_EQ(WaitExit(second, 10000), 1);
  const std::string log = ReadText(cluster.Log("second"));
  EXPECT_NE(log.find("is in use by another coordinator (pid " + std::to_string(first)), std::string::npos) << log;
  EXPECT_EQ(WaitExit(first, 0), -1);  // the first one serves on
  EXPECT_TRUE(Status(cluster.control(), "").contains("jobs"));
}

// A size-limited file system for the state dir, unmounted whatever happens.
class SmallDisk {
 public:
  SmallDisk(const std::filesystem::path& dir, const std::string& size) : dir_(dir) {
    std::filesystem::create_directories(dir_);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
    if (!mounted_) why_ = std::string("cannot mount a tmpfs: ") + std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool Grow(const std::string& size) {
    return ::mount("tmpfs", dir_.c_str(), "tmpfs", MS_REMOUNT, ("size=" + size).c_str()) == 0;
  }
  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }

 private:
  std::filesystem::path dir_;
  bool mounted_ = false;
  std::string why_;
};

// The state DB fills its disk mid-job: the coordinator stops with exit 1 naming the file (memory
// and disk never diverge: nothing uncommitted counted), and after room is made a restart
// continues where the last commit left it, to the reference's history.
TEST(Robustness, AFullDiskStopsTheCoordinatorAndARestartContinuesExactly) {
  Cluster cluster("full-disk");
  SmallDisk disk(cluster.state_dir(), "2m");
  if (!disk.mounted()) GTEST_SKIP() << disk.why() << " (needs root and tmpfs)";
  const std::string yaml = "name: full\ndataset: kitti\nsequences: ['04', '01']\n"
                           "ga:\n  population: 40\n  generations: 12\n  seed: 3\n"
                           "evaluation:\n  task_timeout_s: 20\n  max_attempts: 3\n";
  const ReferenceRun reference = InProcessRun(yaml);
  const pid_t coordinator = cluster.StartCoordinator();
  cluster.StartWorker("w1", 0);
  cluster.StartWorker("w2", 0);
  const std::string job = Submit(cluster.control(), yaml);
  ASSERT_FALSE(job.empty());
  EXPECT_EQ(WaitExit(coordinator, 60000), 1);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("galimo.sqlite"), std::string::npos) << log;
  EXPECT_NE(log.find("full"), std::string::npos) << log;
  EXPECT_NE(log.find(" stops: "), std::string::npos) << log;
  EXPECT_NE(log.find("generation 0 done"), std::string::npos) << "the disk should fill mid-job";
  ASSERT_TRUE(disk.Grow("64m"));
  cluster.StartCoordinator();
  EXPECT_EQ(cluster.WaitDone(job, 90000)["state"], "done");
  const json results = Results(cluster.control(), job);
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
}

// 10,000 status requests back to back from four clients while a job runs on workers with 200 ms
// heartbeats: the requests are served within a per-pass budget, no healthy worker looks dead.
TEST(Robustness, TenThousandStatusRequestsStarveNoHeartbeat) {
  const ReferenceRun reference = InProcessRun(TestJobYaml(4));
  Cluster cluster("control-flood");
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 15);
  cluster.StartWorker("w2", 15);
  const std::string job = Submit(cluster.control(), TestJobYaml(4));
  zmq::context_t context(1);
  wire::Envelope request;
  request.mutable_control_request()->mutable_status();
  const std::string payload = wire::Encode(request);
  std::vector<zmq::socket_t> clients;
  for (int c = 0; c < 4; ++c) {
    clients.emplace_back(context, zmq::socket_type::dealer);
    clients.back().set(zmq::sockopt::linger, 0);
    clients.back().set(zmq::sockopt::sndhwm, 0);
    clients.back().set(zmq::sockopt::rcvhwm, 0);
    clients.back().connect(cluster.control().endpoint);
  }
  for (int i = 0; i < 2500; ++i) {
    for (zmq::socket_t& client : clients) {  // REQ framing: an empty delimiter, then the request
      client.send(zmq::message_t(), zmq::send_flags::sndmore);
      client.send(zmq::buffer(payload), zmq::send_flags::none);
    }
  }
  // Replies to a client that does not read fast enough are dropped at its queue's high-water
  // mark, and counted: every request is answered or accounted for, and nearly all are answered.
  int replies = 0;
  std::int64_t dropped = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (replies + dropped < 10000 && std::chrono::steady_clock::now() < until) {
    for (zmq::socket_t& client : clients) {
      std::vector<zmq::message_t> frames;
      while (zmq::recv_multipart(client, std::back_inserter(frames), zmq::recv_flags::dontwait)) {
        ++replies;
        frames.clear();
      }
    }
    dropped = Service(cluster, "messages_dropped");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(replies + dropped, 10000);
  EXPECT_GE(replies, 9000);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  EXPECT_EQ(Results(cluster.control(), job)["history"], HistoryJson(reference.history));
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_EQ(log.find("removed: silent"), std::string::npos) << log;
  for (const char* w : {"w1", "w2"}) {
    EXPECT_EQ(ReadText(cluster.Log(w)).find("no answer from the coordinator"), std::string::npos) << w;
  }
}

// An evaluator that ignores the request to stop (a hung evaluation) until the test releases it.
class HangingEvaluator : public Evaluator {
 public:
  std::string name() const override { return "hanging"; }
  std::string pipeline_hash() const override { return "hanging-v1"; }
  EvaluationResult Evaluate(const EvaluationRequest&, const ProgressCallback&) override {
    std::unique_lock<std::mutex> lock(mutex_);
    released_cv_.wait(lock, [this] { return released_; });
    return AnalyticErrors(LimoParams{}, "04");
  }
  void Release() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      released_ = true;
    }
    released_cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable released_cv_;
  bool released_ = false;
};

// Past the task's limit the worker asks the evaluation to stop; one that does not stop within the
// hung grace is given up: the worker reports the timeout, says goodbye and returns `hung` (the
// command exits 75 for its supervisor), and the coordinator counts a machine failure.
TEST(Robustness, AHungEvaluationIsGivenUpByTheWorker) {
  zmq::context_t context(1);
  const std::filesystem::path state =
      std::filesystem::temp_directory_path() / ("galimo-hung-" + std::to_string(::getpid()));
  std::filesystem::remove_all(state);
  CoordinatorOptions coordinator_options;
  coordinator_options.worker_endpoint = "inproc://galimo-hung-w";
  coordinator_options.control_endpoint = "inproc://galimo-hung-c";
  coordinator_options.state_dir = state;
  coordinator_options.heartbeat_ms = 100;
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(coordinator_options, &context);
  ASSERT_TRUE(coordinator.ok()) << coordinator.message();
  std::atomic<bool> stop{false};
  std::thread loop([&] { EXPECT_TRUE((*coordinator)->Run(stop).ok()); });
  const std::string job = Submit(coordinator_options.control_endpoint,
                                 "name: hung\ndataset: kitti\nsequences: ['04']\nga:\n  population: 2\n"
                                 "  generations: 1\nevaluation:\n  task_timeout_s: 0.3\n",
                                 &context);
  ASSERT_FALSE(job.empty());
  auto evaluator = std::make_unique<HangingEvaluator>();
  HangingEvaluator* hanging = evaluator.get();
  WorkerOptions worker_options;
  worker_options.coordinator_endpoint = coordinator_options.worker_endpoint;
  worker_options.worker_id = "stuck";
  worker_options.heartbeat_ms = 100;
  worker_options.hung_grace_s = 0.3;
  WorkerOutcome outcome;
  {
    WorkerService worker(worker_options, {*LoadWorkerDataset(kTestDataset)}, std::move(evaluator), &context);
    const auto start = std::chrono::steady_clock::now();
    outcome = worker.Run(stop);
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10));
    hanging->Release();  // let the evaluation thread end, so the worker can be destroyed
  }
  EXPECT_TRUE(outcome.hung);
  EXPECT_TRUE(WaitFor([&] {
    const json all = Status(coordinator_options.control_endpoint, "", &context);
    return all.contains("service") && all["service"]["machine_failures"].get<int>() >= 1;
  }, 5000));
  stop = true;
  loop.join();
  std::filesystem::remove_all(state);
}

}  // namespace
}  // namespace galimo::testing
