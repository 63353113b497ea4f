// End-to-end tests of the service: real `galimo coordinator` and `galimo worker` processes on
// 127.0.0.1 (ports the OS chooses, published in the coordinator's endpoint file), the analytic
// evaluator, short heartbeats (200 ms, dead after 600 ms).

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "common/random.hpp"
#include "proto/endpoint_file.hpp"
#include "proto/wire.hpp"
#include "tests/service/cluster_util.hpp"

namespace galimo::testing {
namespace {

// A finished job's results against the in-process reference run of the same job.
void ExpectMatchesReference(const json& results, const ReferenceRun& reference) {
  ASSERT_TRUE(results.contains("history")) << results.dump();
  EXPECT_EQ(results["state"], "done");
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_FALSE(results["best"]["fitness"].is_null());
  EXPECT_FALSE(results["stock"]["fitness"].is_null());
  EXPECT_FALSE(results["holdout"]["best"]["00"].is_null());
  EXPECT_FALSE(results["holdout"]["stock"]["00"].is_null());
  EXPECT_GT(results["best"]["fitness"].get<double>(), results["stock"]["fitness"].get<double>());
}

TEST(Cluster, TwoWorkersOneWorkerAndInProcessGiveTheSameHistory) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  json two_results, one_results;
  {
    Cluster cluster("two");
    cluster.StartCoordinator();
    cluster.StartWorker("w1", 30);
    cluster.StartWorker("w2", 30);
    // A worker whose sequence 04 has other data (another fingerprint) gets none of the job. It
    // lacks the holdout 00, so the job cannot be pinned to its data.
    cluster.StartWorker("w-other-data", 5, "kitti=virtual:04=270,01=1101");
    ASSERT_TRUE(cluster.WaitJoined({"w1", "w2", "w-other-data"}));
    const std::string job = Submit(cluster.control(), TestJobYaml());
    ASSERT_FALSE(job.empty());
    EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
    two_results = Results(cluster.control(), job);
    EXPECT_GT(cluster.Evaluations("w1"), 0);
    EXPECT_GT(cluster.Evaluations("w2"), 0);
    EXPECT_EQ(cluster.Evaluations("w-other-data"), 0);
    EXPECT_NE(ReadText(cluster.Log("coordinator")).find("fingerprint of sequence 04"), std::string::npos);
  }
  {
    Cluster cluster("one");
    cluster.StartCoordinator();
    cluster.StartWorker("solo", 0);
    const std::string job = Submit(cluster.control(), TestJobYaml());
    EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
    one_results = Results(cluster.control(), job);
  }
  ExpectMatchesReference(two_results, reference);
  ExpectMatchesReference(one_results, reference);
  EXPECT_EQ(two_results["best"]["chromosome"], one_results["best"]["chromosome"]);
  EXPECT_EQ(two_results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
  EXPECT_EQ(one_results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
}

TEST(Cluster, KilledWorkerTaskIsDispatchedAgain) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("killworker");
  cluster.StartCoordinator();
  const pid_t victim = cluster.StartWorker("victim", 150);
  cluster.StartWorker("survivor", 20);
  const std::string job = Submit(cluster.control(), TestJobYaml());
  ASSERT_TRUE(WaitFor([&] { return cluster.WorkerBusy("victim"); }, 10000));
  cluster.Signal(victim, SIGKILL);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  const json results = Results(cluster.control(), job);
  ExpectMatchesReference(results, reference);
  EXPECT_GE(results["evaluations"]["retried"].get<int>(), 1);
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("worker victim removed"), std::string::npos);
  EXPECT_NE(log.find("goes back to the queue"), std::string::npos);
}

// Workers that hold several tasks at once (a prefetch window: tasks and results travel in
// batches) give the same history whatever their capacity, and a killed one's tasks in hand are
// all done again elsewhere.
TEST(Cluster, WorkersWithPrefetchWindowsGiveTheSameHistory) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("prefetch");
  cluster.StartCoordinator();
  const pid_t victim = cluster.StartWorker("victim", 100, kTestDataset, {"--capacity", "4"});
  cluster.StartWorker("w3", 5, kTestDataset, {"--capacity", "3"});
  cluster.StartWorker("w1", 10);
  ASSERT_TRUE(cluster.WaitJoined({"victim", "w3", "w1"}));
  const std::string job = Submit(cluster.control(), TestJobYaml());
  ASSERT_TRUE(WaitFor([&] { return cluster.WorkerBusy("victim"); }, 10000));
  cluster.Signal(victim, SIGKILL);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  const json results = Results(cluster.control(), job);
  ExpectMatchesReference(results, reference);
  EXPECT_EQ(results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
  EXPECT_GT(cluster.Evaluations("w3"), 0);
  EXPECT_GT(cluster.Evaluations("w1"), 0);
  EXPECT_NE(ReadText(cluster.Log("coordinator")).find("worker victim removed"), std::string::npos);
}

TEST(Cluster, KilledCoordinatorResumesWithoutRedoingFinishedEvaluations) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("killcoordinator");
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 40);
  cluster.StartWorker("w2", 40);
  const std::string job = Submit(cluster.control(), TestJobYaml());
  ASSERT_TRUE(WaitFor([&] { return Status(cluster.control(), job).value("generation", 0) >= 2; }, 20000));
  cluster.Signal(cluster.coordinator(), SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  cluster.StartCoordinator();
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  const json results = Results(cluster.control(), job);
  ExpectMatchesReference(results, reference);
  // Every distinct evaluation was committed exactly once; the workers ran at most the (at most
  // two) tasks in flight at the kill a second time.
  EXPECT_EQ(results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
  const int ran = cluster.Evaluations("w1") + cluster.Evaluations("w2");
  EXPECT_GE(ran, int(reference.distinct_evaluations));
  EXPECT_LE(ran, int(reference.distinct_evaluations) + 2);
  EXPECT_NE(ReadText(cluster.Log("coordinator")).find("continues at generation"), std::string::npos);
  // The evaluations table has no unique key (docs/design.md, "The fitness cache"): the restarted
  // coordinator wrote none of them twice.
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open_v2((cluster.state_dir() + "/galimo.sqlite").c_str(), &db, SQLITE_OPEN_READONLY,
                            nullptr),
            SQLITE_OK);
  sqlite3_stmt* count = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "SELECT COUNT(*), COUNT(DISTINCT key) FROM evaluations", -1, &count, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(count), SQLITE_ROW);
  EXPECT_GT(sqlite3_column_int(count, 0), 0);
  EXPECT_EQ(sqlite3_column_int(count, 0), sqlite3_column_int(count, 1));
  sqlite3_finalize(count);
  sqlite3_close(db);
}

TEST(Cluster, StoppedWorkerLeaseExpiresAndItsLateResultIsDropped) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("sigstop");
  cluster.StartCoordinator();
  const pid_t sleeper = cluster.StartWorker("sleeper", 100);
  cluster.StartWorker("awake", 10);
  const std::string job = Submit(cluster.control(), TestJobYaml());
  ASSERT_TRUE(WaitFor([&] { return cluster.WorkerBusy("sleeper"); }, 10000));
  cluster.Signal(sleeper, SIGSTOP);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  cluster.Signal(sleeper, SIGCONT);
  // Its stale task ends either way: the result arrives on the expired lease and is dropped, or
  // the worker rejoins first, still holding it, and is told to abandon it.
  EXPECT_TRUE(WaitFor([&] {
    const std::string log = ReadText(cluster.Log("coordinator"));
    return log.find("late result dropped") != std::string::npos ||
           log.find("worker sleeper rejoined holding task") != std::string::npos;
  }, 10000)) << ReadText(cluster.Log("coordinator"));
  const json results = Results(cluster.control(), job);
  ExpectMatchesReference(results, reference);
  EXPECT_NE(ReadText(cluster.Log("coordinator")).find("worker sleeper removed"), std::string::npos);
}

// Garbage of every kind at both sockets while a job runs beside it.
// The two flooding peers (a worker-side and a control-side DEALER). Kept open until the
// coordinator has read everything: a closing socket may drop what its queue still holds.
struct Flooders {
  zmq::socket_t peer, client;
};

Flooders Flood(zmq::context_t& context, const std::string& workers, const std::string& control, int n) {
  Rng rng(5);
  Flooders flooders{zmq::socket_t(context, zmq::socket_type::dealer),
                    zmq::socket_t(context, zmq::socket_type::dealer)};
  zmq::socket_t& peer = flooders.peer;
  zmq::socket_t& client = flooders.client;
  for (zmq::socket_t* s : {&peer, &client}) s->set(zmq::sockopt::linger, 0);
  peer.connect(workers);
  client.connect(control);
  wire::Envelope result;
  wire::Result& ghost = *result.mutable_results()->add_results();
  ghost.set_job_id("1");
  ghost.set_task_id(123456789);
  ghost.set_attempt(1);
  ghost.set_worker_id("ghost");
  ghost.set_status(wire::RESULT_STATUS_FAILED);
  wire::Envelope hello;
  hello.mutable_hello()->set_worker_id("half");
  wire::Envelope old = result;
  old.set_protocol_version(99);
  const std::vector<std::string> samples = {wire::Encode(result), wire::Encode(hello),
                                            old.SerializeAsString(), std::string()};
  for (int i = 0; i < n; ++i) {
    std::string bytes(rng.UniformIndex(200), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.UniformIndex(256));
    if (i % 3 == 0) bytes = samples[rng.UniformIndex(samples.size())];
    const bool multi = i % 7 == 0;
    for (zmq::socket_t* s : {&peer, &client}) {
      if (multi) s->send(zmq::buffer(bytes), zmq::send_flags::sndmore);
      s->send(zmq::buffer(bytes), zmq::send_flags::none);
    }
  }
  return flooders;
}

TEST(Cluster, TenThousandMalformedMessagesChangeNothing) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("flood");
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 20);
  cluster.StartWorker("w2", 20);
  const std::string job = Submit(cluster.control(), TestJobYaml());
  zmq::context_t context(1);
  const Flooders flooders = Flood(context, cluster.workers(), cluster.control().endpoint, 10000);
  // Oversized messages (above the 1 MiB maximum) are cut off by the transport.
  zmq::socket_t big(context, zmq::socket_type::dealer);
  big.set(zmq::sockopt::linger, 0);
  big.connect(cluster.workers());
  big.send(zmq::buffer(std::string(2 << 20, 'x')), zmq::send_flags::none);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  ExpectMatchesReference(Results(cluster.control(), job), reference);
  // Control requests are served within a per-pass budget: the flood drains over a few passes.
  json all;
  EXPECT_TRUE(WaitFor([&] {
    all = Status(cluster.control(), "");
    return all.contains("service") && all["service"]["messages_dropped"].get<int>() >= 10000;
  }, 10000)) << all.dump();
  EXPECT_EQ(WaitExit(cluster.coordinator(), 0), -1);  // still running
}

TEST(Cluster, InvalidJobIsRefusedWithEveryProblem) {
  Cluster cluster("refuse");
  cluster.StartCoordinator();
  const std::string file = (cluster.dir() / "bad.yaml").string();
  std::ofstream(file) << "name: ok\nsequences: []\nmetric: bogus\nga:\n  population: 1\n  colour: red\n";
  const pid_t submit = cluster.Start({GALIMO_BINARY, "submit", file, "--control", cluster.control().endpoint}, "submit");
  EXPECT_EQ(WaitExit(submit, 10000), 1);
  const std::string out = ReadText(cluster.Log("submit"));
  for (const char* needle : {"dataset: required", "sequences: required", "metric: unknown",
                             "ga.population", "ga.colour: unknown key"}) {
    EXPECT_NE(out.find(needle), std::string::npos) << needle << " not in: " << out;
  }
  EXPECT_TRUE(Status(cluster.control(), "")["jobs"].empty());
}

TEST(Cluster, WorkerOfAnotherProtocolVersionIsRejectedAndExits) {
  Cluster cluster("version");
  cluster.StartCoordinator();
  const pid_t worker = cluster.StartWorker("old", 0, kTestDataset, {"--protocol-version", "1"});
  EXPECT_EQ(WaitExit(worker, 10000), 1);
  EXPECT_NE(ReadText(cluster.Log("old")).find("protocol version 1 is not supported"), std::string::npos);
}

TEST(Cluster, ResumeRunsMoreGenerationsAndForksFromACheckpoint) {
  const ReferenceRun seven = InProcessRun(TestJobYaml(7));
  Cluster cluster("resume");
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 0);
  const std::string job = Submit(cluster.control(), TestJobYaml(5));
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  wire::ControlRequest resume;
  resume.mutable_resume()->set_job_id(job);
  EXPECT_TRUE(Control(cluster.control(), resume).contains("errors"));  // nothing left to run
  resume.mutable_resume()->set_generations(2);
  EXPECT_EQ(Control(cluster.control(), resume)["job"], job);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  EXPECT_EQ(Results(cluster.control(), job)["history"], HistoryJson(seven.history));
  resume.mutable_resume()->set_generations(0);
  resume.mutable_resume()->set_fork(true);
  resume.mutable_resume()->set_from_generation(2);
  const json fork = Control(cluster.control(), resume);
  ASSERT_TRUE(fork.contains("job")) << fork.dump();
  EXPECT_NE(fork["job"], job);
  const std::string fork_id = fork["job"].get<std::string>();
  EXPECT_EQ(cluster.WaitDone(fork_id)["state"], "done");
  const json forked = Results(cluster.control(), fork_id);
  EXPECT_EQ(forked["history"], Results(cluster.control(), job)["history"]);  // 7 generations again
  EXPECT_EQ(forked["evaluations"]["unique"].get<int>(), 0);  // everything came from the cache
}

TEST(Cluster, NoCoordinatorMeansAClearErrorAfterTheTimeout) {
  const std::string log = (std::filesystem::temp_directory_path() / ("galimo-nocoord-" + std::to_string(::getpid()))).string();
  const SilentListener nobody;
  const pid_t status = Spawn({GALIMO_BINARY, "status", "--control", nobody.endpoint()}, log);
  EXPECT_EQ(WaitExit(status, 15000), 1);
  EXPECT_NE(ReadText(log).find("no coordinator answered"), std::string::npos);
  std::filesystem::remove(log);
}

}  // namespace
}  // namespace galimo::testing

namespace galimo::testing {
namespace {

// The worker stops an evaluation at the task's time limit itself and reports a timeout; the task
// goes to another worker, and after max_attempts timeouts it is final as failed.
TEST(Cluster, TaskPastItsTimeoutIsStoppedByTheWorkerRetriedThenFinalAsFailed) {
  Cluster cluster("timeout");
  cluster.StartCoordinator();
  for (int i = 0; i < 4; ++i) cluster.StartWorker("slow" + std::to_string(i), 2000);
  const std::string job = Submit(cluster.control(),
                                 "name: t\ndataset: kitti\nsequences: ['04']\nga:\n  population: 2\n"
                                 "  generations: 1\nevaluation:\n  task_timeout_s: 0.2\n  max_attempts: 2\n");
  EXPECT_EQ(cluster.WaitDone(job, 20000)["state"], "done");
  const json results = Results(cluster.control(), job);
  EXPECT_GE(results["evaluations"]["failed"].get<int>(), 2);
  EXPECT_GE(results["evaluations"]["retried"].get<int>(), 2);
  EXPECT_EQ(results["history"][0]["best_fitness"].get<double>(), 0.0);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("goes to another worker"), std::string::npos);
  EXPECT_NE(log.find("timed out 2 times"), std::string::npos);
  EXPECT_GE(Status(cluster.control(), "")["service"]["machine_failures"].get<int>(), 2);
}

TEST(Cluster, SigtermHandsBackTheTaskSaysGoodbyeAndExitsZero) {
  const ReferenceRun reference = InProcessRun(TestJobYaml());
  Cluster cluster("sigterm");
  cluster.StartCoordinator();
  const pid_t leaving = cluster.StartWorker("leaving", 3000, kTestDataset, {"--stop-grace-s", "0.2"});
  cluster.StartWorker("staying", 5);
  const std::string job = Submit(cluster.control(), TestJobYaml());
  ASSERT_TRUE(WaitFor([&] { return cluster.WorkerBusy("leaving"); }, 10000));
  cluster.Signal(leaving, SIGTERM);
  EXPECT_EQ(WaitExit(leaving, 3000), 0);
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  ExpectMatchesReference(Results(cluster.control(), job), reference);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("handed back task"), std::string::npos);
  EXPECT_NE(log.find("worker leaving removed: said goodbye"), std::string::npos);
}

}  // namespace
}  // namespace galimo::testing

namespace galimo::testing {
namespace {

// The real `limo` evaluator behind the service, on the 5-frame KITTI fixture.
TEST(Cluster, LimoEvaluatorOnTheKittiFixture) {
  Cluster cluster("limo");
  cluster.StartCoordinator();
  const std::string fixture = std::string(GALIMO_FIXTURES_DIR) + "/kitti/seq00_first5";
  cluster.Start({GALIMO_BINARY, "worker", "--coordinator", cluster.workers(), "--dataset",
                 "kitti=" + fixture, "--evaluator", "limo", "--cache-dir",
                 (cluster.dir() / "cache").string(), "--id", "limo1", "--heartbeat-ms", "100"},
                "limo1");
  const std::string job = Submit(cluster.control(),
                                 "name: limo\ndataset: kitti\nsequences: ['00']\nmetric: ape_rmse\n"
                                 "ga:\n  population: 2\n  generations: 1\n  seeds: [stock]\n"
                                 "evaluation:\n  task_timeout_s: 120\n  max_attempts: 1\n");
  EXPECT_EQ(cluster.WaitDone(job, 90000)["state"], "done");
  const json results = Results(cluster.control(), job);
  ASSERT_TRUE(results.contains("stock")) << results.dump();
  const json& stock = results["stock"]["errors"]["00"];
  ASSERT_FALSE(stock.is_null());
  EXPECT_EQ(stock["frames"], 5);
  EXPECT_EQ(stock["worker"], "limo1");
  EXPECT_GE(results["evaluations"]["unique"].get<int>(), 2);
  wire::ControlRequest workers;
  workers.mutable_workers();
  const json listed = Control(cluster.control(), workers);
  EXPECT_EQ(listed["workers"][0]["evaluator"], "limo");
  EXPECT_EQ(listed["workers"][0]["datasets"]["kitti"]["00"]["frames"], 5);
}

}  // namespace
}  // namespace galimo::testing

namespace galimo::testing {
namespace {

// Issue 6: a two-worker cluster with the `limo` evaluator on a short generated sequence runs a
// tiny job to completion, and both the tuned and the stock parameters get real errors.
TEST(Cluster, TwoLimoWorkersTuneOnAGeneratedSequence) {
  Cluster cluster("limo-synth");
  const std::string data = (cluster.dir() / "data").string();
  const std::string synth = std::string(GALIMO_BINARY) +
                            " synth --scenario urban --sequence 04 --frames 20 --seed 3 --out " +
                            data + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(synth.c_str()), 0) << synth;
  cluster.StartCoordinator();
  for (const std::string id : {"limo1", "limo2"}) {
    cluster.Start({GALIMO_BINARY, "worker", "--coordinator", cluster.workers(), "--dataset",
                   "synth=" + data, "--evaluator", "limo", "--cache-dir",
                   (cluster.dir() / ("cache-" + id)).string(), "--id", id, "--heartbeat-ms", "100"},
                  id);
  }
  const std::string job = Submit(cluster.control(),
                                 "name: limo-synth\ndataset: synth\nsequences: ['04']\n"
                                 "metric: ape_rmse\n"
                                 "ga:\n  population: 4\n  generations: 2\n  seeds: [stock]\n"
                                 "evaluation:\n  task_timeout_s: 120\n  max_attempts: 2\n");
  EXPECT_EQ(cluster.WaitDone(job, 150000)["state"], "done");
  const json results = Results(cluster.control(), job);
  ASSERT_TRUE(results.contains("stock") && results.contains("best")) << results.dump();
  const json& stock = results["stock"]["errors"]["04"];
  ASSERT_FALSE(stock.is_null()) << results.dump();
  EXPECT_EQ(stock["frames"], 20);
  EXPECT_GT(stock["ape_rmse_m"].get<double>(), 0.0);
  EXPECT_LT(stock["ape_rmse_m"].get<double>(), 2.0);  // 20 frames of urban driving, about 25 m
  EXPECT_GE(results["best"]["fitness"].get<double>(), results["stock"]["fitness"].get<double>());
  EXPECT_EQ(results["generations_done"], 2);
  EXPECT_EQ(results["evaluations"]["failed"], 0);
}

}  // namespace
}  // namespace galimo::testing
