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

void RunJobInProcess(const std::string& workers, const std::string& control, int num_workers) {
  const auto state = std::filesystem::temp_directory_path() /
                     ("galimo-transport-" + std::to_string(::getpid()) + "-" + std::to_string(num_workers));
  std::filesystem::remove_all(state);
  zmq::context_t context(1);
  CoordinatorOptions options;
  options.worker_endpoint = workers;
  options.control_endpoint = control;
  options.state_dir = state;
  options.heartbeat_ms = 100;
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(options, &context);
  ASSERT_TRUE(coordinator.ok()) << coordinator.message();
  std::atomic<bool> stop{false};
  std::thread loop([&] { EXPECT_TRUE((*coordinator)->Run(stop).ok()); });
  std::vector<std::thread> threads;
  for (int i = 0; i < num_workers; ++i) {
    threads.emplace_back([&, i] {
      WorkerOptions worker;
      worker.coordinator_endpoint = (*coordinator)->worker_endpoint();
      worker.worker_id = "t" + std::to_string(i);
      worker.heartbeat_ms = 100;
      WorkerService service(worker, {*LoadWorkerDataset(kTestDataset)},
                            std::make_unique<AnalyticEvaluator>(AnalyticEvaluatorOptions{}), &context);
      EXPECT_TRUE(service.Run(stop).status.ok());
    });
  }
  const std::string endpoint = (*coordinator)->control_endpoint();
  const std::string job = Submit(endpoint, TestJobYaml(), &context);
  ASSERT_EQ(job, "1");
  json status;
  EXPECT_TRUE(WaitFor([&] { return IsFinished(status = Status(endpoint, job, &context)); }, 30000));
  const json results = Results(endpoint, job, &context);
  stop = true;
  for (std::thread& t : threads) t.join();
  loop.join();
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
  std::filesystem::remove_all(state);
}

// Two jobs at once share the workers round robin: both finish with their own exact histories,
// and neither waits for the other to end.
TEST(Transport, TwoJobsShareTheWorkers) {
  const auto state = std::filesystem::temp_directory_path() / ("galimo-fair-" + std::to_string(::getpid()));
  std::filesystem::remove_all(state);
  zmq::context_t context(1);
  CoordinatorOptions options;
  options.worker_endpoint = "inproc://galimo-fair-w";
  options.control_endpoint = "inproc://galimo-fair-c";
  options.state_dir = state;
  options.heartbeat_ms = 100;
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(options, &context);
  ASSERT_TRUE(coordinator.ok()) << coordinator.message();
  std::atomic<bool> stop{false};
  std::thread loop([&] { EXPECT_TRUE((*coordinator)->Run(stop).ok()); });
  std::vector<std::thread> threads;
  for (int i = 0; i < 2; ++i) {
    threads.emplace_back([&, i] {
      WorkerOptions worker;
      worker.coordinator_endpoint = options.worker_endpoint;
      worker.worker_id = "f" + std::to_string(i);
      WorkerService service(worker, {*LoadWorkerDataset(kTestDataset)},
                            std::make_unique<AnalyticEvaluator>(AnalyticEvaluatorOptions{2}), &context);
      EXPECT_TRUE(service.Run(stop).status.ok());
    });
  }
  std::string yaml_b = TestJobYaml(5, "other");
  yaml_b.replace(yaml_b.find("seed: 11"), 8, "seed: 12");
  const std::string a = Submit(options.control_endpoint, TestJobYaml(), &context);
  const std::string b = Submit(options.control_endpoint, yaml_b, &context);
  json sa, sb;
  ASSERT_TRUE(WaitFor([&] {
    sa = Status(options.control_endpoint, a, &context);
    sb = Status(options.control_endpoint, b, &context);
    return IsFinished(sa) || IsFinished(sb);
  }, 30000));
  // When the first ends, the other is at most a couple of generations behind.
  EXPECT_GE(std::min(sa["generation"].get<int>(), sb["generation"].get<int>()), 3);
  ASSERT_TRUE(WaitFor([&] {
    return IsFinished(Status(options.control_endpoint, a, &context)) &&
           IsFinished(Status(options.control_endpoint, b, &context));
  }, 30000));
  EXPECT_EQ(Results(options.control_endpoint, a, &context)["history"],
            HistoryJson(InProcessRun(TestJobYaml()).history));
  EXPECT_EQ(Results(options.control_endpoint, b, &context)["history"], HistoryJson(InProcessRun(yaml_b).history));
  stop = true;
  for (std::thread& t : threads) t.join();
  loop.join();
  std::filesystem::remove_all(state);
}

// Two identical jobs at once: every evaluation runs once, in one job or the other.
TEST(Transport, IdenticalJobsAtOnceEvaluateEachThingOnce) {
  const auto state = std::filesystem::temp_directory_path() / ("galimo-twin-" + std::to_string(::getpid()));
  std::filesystem::remove_all(state);
  zmq::context_t context(1);
  CoordinatorOptions options;
  options.worker_endpoint = "inproc://galimo-twin-w";
  options.control_endpoint = "inproc://galimo-twin-c";
  options.state_dir = state;
  options.heartbeat_ms = 100;
  StatusOr<std::unique_ptr<Coordinator>> coordinator = Coordinator::Create(options, &context);
  ASSERT_TRUE(coordinator.ok()) << coordinator.message();
  std::atomic<bool> stop{false};
  std::thread loop([&] { EXPECT_TRUE((*coordinator)->Run(stop).ok()); });
  std::vector<std::thread> threads;
  for (int i = 0; i < 3; ++i) {
    threads.emplace_back([&, i] {
      WorkerOptions worker;
      worker.coordinator_endpoint = options.worker_endpoint;
      worker.worker_id = "twin" + std::to_string(i);
      WorkerService service(worker, {*LoadWorkerDataset(kTestDataset)},
                            std::make_unique<AnalyticEvaluator>(AnalyticEvaluatorOptions{3}), &context);
      EXPECT_TRUE(service.Run(stop).status.ok());
    });
  }
  const std::string a = Submit(options.control_endpoint, TestJobYaml(5, "twin-a"), &context);
  const std::string b = Submit(options.control_endpoint, TestJobYaml(5, "twin-b"), &context);
  ASSERT_TRUE(WaitFor([&] {
    return IsFinished(Status(options.control_endpoint, a, &context)) &&
           IsFinished(Status(options.control_endpoint, b, &context));
  }, 40000));
  const json ra = Results(options.control_endpoint, a, &context);
  const json rb = Results(options.control_endpoint, b, &context);
  stop = true;
  for (std::thread& t : threads) t.join();
  loop.join();
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  EXPECT_EQ(ra["history"], HistoryJson(reference.history));
  EXPECT_EQ(rb["history"], HistoryJson(reference.history));
  EXPECT_EQ(ra["evaluations"]["unique"].get<int>() + rb["evaluations"]["unique"].get<int>(),
            int(reference.distinct_evaluations));
  std::filesystem::remove_all(state);
}

TEST(Transport, JobOverInproc) { RunJobInProcess("inproc://galimo-w", "inproc://galimo-c", 3); }

TEST(Transport, JobOverTcpWithEphemeralPorts) {
  RunJobInProcess("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", 2);
}

}  // namespace
}  // namespace galimo::testing
