// The coordinator and workers in one process (threads), over inproc:// and tcp://127.0.0.1.

#include <atomic>
#include <thread>

#include <gtest/gtest.h>
#include <zmq.hpp>

#include "coordinator/service/coordinator.hpp"
#include "tests/service/service_test_util.hpp"
#include "worker/service/worker_service.hpp"

namespace galimo::testing {
namespace {

// A coordinator and `num_workers` analytic workers as threads of this process, sharing one ZeroMQ
// context; stopped, joined and cleaned up by the destructor.
class InProcessCluster {
 public:
  InProcessCluster(const std::string& name, const std::string& worker_endpoint,
                   const std::string& control_endpoint, int num_workers, int evaluation_delay_ms)
      : state_(std::filesystem::temp_directory_path() /
               ("galimo-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(state_);
    CoordinatorOptions options;
    options.worker_endpoint = worker_endpoint;
    options.control_endpoint = control_endpoint;
    options.state_dir = state_;
    options.heartbeat_ms = 100;
    StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(options, &context_);
    if (!coordinator.ok()) {
      ADD_FAILURE() << coordinator.message();
      return;
    }
    coordinator_ = std::move(*coordinator);
    loop_ = std::thread([this] { EXPECT_TRUE(coordinator_->Run(stop_).ok()); });
    for (int i = 0; i < num_workers; ++i) {
      workers_.emplace_back([this, name, i, evaluation_delay_ms] {
        WorkerOptions worker;
        worker.coordinator_endpoint = coordinator_->worker_endpoint();
        worker.worker_id = name + std::to_string(i);
        worker.heartbeat_ms = 100;
        WorkerService service(worker, {*LoadWorkerDataset(kTestDataset)},
                              std::make_unique<AnalyticEvaluator>(AnalyticEvaluatorOptions{evaluation_delay_ms}),
                              &context_);
        EXPECT_TRUE(service.Run(stop_).status.ok());
      });
    }
  }
  ~InProcessCluster() {
    stop_ = true;
    for (std::thread& t : workers_) t.join();
    if (loop_.joinable()) loop_.join();
    std::filesystem::remove_all(state_);
  }
  InProcessCluster(const InProcessCluster&) = delete;
  InProcessCluster& operator=(const InProcessCluster&) = delete;

  bool started() const { return coordinator_ != nullptr; }
  zmq::context_t* context() { return &context_; }
  std::string control() const { return coordinator_->control_endpoint(); }
  std::string Submit(const std::string& yaml) { return testing::Submit(control(), yaml, &context_); }
  json Status(const std::string& job) { return testing::Status(control(), job, &context_); }
  json Results(const std::string& job) { return testing::Results(control(), job, &context_); }
  bool Finished(const std::string& job) { return IsFinished(Status(job)); }

 private:
  const std::filesystem::path state_;
  zmq::context_t context_{1};
  std::unique_ptr<Coordinator> coordinator_;
  std::atomic<bool> stop_{false};
  std::thread loop_;
  std::vector<std::thread> workers_;
};

void RunJobInProcess(const std::string& workers, const std::string& control, int num_workers) {
  InProcessCluster cluster("transport-" + std::to_string(num_workers), workers, control, num_workers, 0);
  ASSERT_TRUE(cluster.started());
  const std::string job = cluster.Submit(TestJobYaml());
  ASSERT_EQ(job, "1");
  EXPECT_TRUE(WaitFor([&] { return cluster.Finished(job); }, 30000));
  const json results = cluster.Results(job);
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
}

// Two jobs at once share the workers round robin: both finish with their own exact histories,
// and neither waits for the other to end.
TEST(Transport, TwoJobsShareTheWorkers) {
  InProcessCluster cluster("fair", "inproc://galimo-fair-w", "inproc://galimo-fair-c", 2, 2);
  ASSERT_TRUE(cluster.started());
  std::string yaml_b = TestJobYaml(5, "other");
  yaml_b.replace(yaml_b.find("seed: 11"), 8, "seed: 12");
  const std::string a = cluster.Submit(TestJobYaml());
  const std::string b = cluster.Submit(yaml_b);
  json sa, sb;
  ASSERT_TRUE(WaitFor([&] {
    sa = cluster.Status(a);
    sb = cluster.Status(b);
    return IsFinished(sa) || IsFinished(sb);
  }, 30000));
  // When the first ends, the other is at most a couple of generations behind.
  EXPECT_GE(std::min(sa["generation"].get<int>(), sb["generation"].get<int>()), 3);
  ASSERT_TRUE(WaitFor([&] { return cluster.Finished(a) && cluster.Finished(b); }, 30000));
  EXPECT_EQ(cluster.Results(a)["history"], HistoryJson(InProcessRun(TestJobYaml()).history));
  EXPECT_EQ(cluster.Results(b)["history"], HistoryJson(InProcessRun(yaml_b).history));
}

// Two identical jobs at once: every evaluation runs once, in one job or the other.
TEST(Transport, IdenticalJobsAtOnceEvaluateEachThingOnce) {
  InProcessCluster cluster("twin", "inproc://galimo-twin-w", "inproc://galimo-twin-c", 3, 3);
  ASSERT_TRUE(cluster.started());
  const std::string a = cluster.Submit(TestJobYaml(5, "twin-a"));
  const std::string b = cluster.Submit(TestJobYaml(5, "twin-b"));
  ASSERT_TRUE(WaitFor([&] { return cluster.Finished(a) && cluster.Finished(b); }, 40000));
  const json ra = cluster.Results(a);
  const json rb = cluster.Results(b);
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  EXPECT_EQ(ra["history"], HistoryJson(reference.history));
  EXPECT_EQ(rb["history"], HistoryJson(reference.history));
  EXPECT_EQ(ra["evaluations"]["unique"].get<int>() + rb["evaluations"]["unique"].get<int>(),
            int(reference.distinct_evaluations));
}

TEST(Transport, JobOverInproc) { RunJobInProcess("inproc://galimo-w", "inproc://galimo-c", 3); }

TEST(Transport, JobOverTcpWithEphemeralPorts) {
  RunJobInProcess("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", 2);
}

}  // namespace
}  // namespace galimo::testing
