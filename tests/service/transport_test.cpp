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

TEST(Transport, JobOverInproc) { RunJobInProcess("inproc://galimo-w", "inproc://galimo-c", 3); }

TEST(Transport, JobOverTcpWithEphemeralPorts) {
  RunJobInProcess("tcp://127.0.0.1:*", "tcp://127.0.0.1:*", 2);
}

}  // namespace
}  // namespace galimo::testing
