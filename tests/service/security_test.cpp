// Peers that are not ours: unauthenticated connections, unknown keys, read-only clients, a
// forger that reads task ids and posts results for them, an impostor that takes a real worker's
// name. Real processes on 127.0.0.1 with CURVE keys made by `galimo keygen`'s code.

#include <gtest/gtest.h>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "common/hash.hpp"
#include "proto/curve_keys.hpp"
#include "proto/wire.hpp"
#include "tests/service/cluster_util.hpp"

namespace galimo::testing {
namespace {

// A socket that tries exactly one connection (no reconnects): one handshake per socket.
zmq::socket_t OneShot(zmq::context_t& context, zmq::socket_type type) {
  zmq::socket_t socket(context, type);
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::reconnect_ivl, -1);
  return socket;
}

std::string HelloBytes(const std::string& id) {
  wire::Envelope envelope;
  wire::WorkerHello& hello = *envelope.mutable_hello();
  hello.set_worker_id(id);
  hello.set_pipeline_hash("analytic-v2");
  hello.set_evaluator("analytic");
  hello.set_capacity(1);
  return wire::Encode(envelope);
}

std::string StatusRequestBytes() {
  wire::Envelope envelope;
  envelope.mutable_control_request()->mutable_status();
  return wire::Encode(envelope);
}

// Whether any message arrives on `socket` within `ms`.
bool Answered(zmq::socket_t& socket, int ms) {
  zmq::pollitem_t items[] = {{socket.handle(), 0, ZMQ_POLLIN, 0}};
  zmq::poll(items, 1, std::chrono::milliseconds(ms));
  return items[0].revents & ZMQ_POLLIN;
}

std::int64_t Service(const Cluster& cluster, const char* counter) {
  const json all = Status(cluster.control(), "");
  return all.contains("service") ? all["service"][counter].get<std::int64_t>() : -1;
}

TEST(Security, EveryUnauthenticatedConnectionIsRefusedAndCounted) {
  const ReferenceRun reference = InProcessRun(TestJobYaml(3));
  Cluster cluster("curve-refuse");
  cluster.UseKeys({"w1", "w2"});
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 10);
  cluster.StartWorker("w2", 10);
  const std::string job = Submit(cluster.control(), TestJobYaml(3));
  ASSERT_FALSE(job.empty());
  const std::string control = cluster.control().endpoint;
  zmq::context_t context(1);
  std::vector<zmq::socket_t> attackers;
  // 1. No CURVE at all, on both sockets. 2. CURVE with keys nobody admitted. 3. A worker's real
  // key on the control socket (admitted for workers only).
  for (int i = 0; i < 10; ++i) {
    for (const std::string* endpoint : {&cluster.workers(), &control}) {
      attackers.push_back(OneShot(context, zmq::socket_type::dealer));
      attackers.back().connect(*endpoint);
      const StatusOr<wire::CurveKey> stranger = wire::GenerateCurveKey("stranger" + std::to_string(i));
      attackers.push_back(OneShot(context, zmq::socket_type::dealer));
      wire::MakeCurveClient(attackers.back(), {*stranger, cluster.CoordinatorPublicKey()});
      attackers.back().connect(*endpoint);
    }
    attackers.push_back(OneShot(context, zmq::socket_type::dealer));
    wire::MakeCurveClient(attackers.back(), {*wire::ReadSecretKey(cluster.SecretKey("w1")),
                                             cluster.CoordinatorPublicKey()});
    attackers.back().connect(control);
  }
  for (std::size_t i = 0; i < attackers.size(); ++i) {
    const std::string bytes = i % 5 >= 2 ? StatusRequestBytes() : HelloBytes("intruder");
    attackers[i].send(zmq::buffer(bytes), zmq::send_flags::dontwait);
  }
  const std::int64_t attempts = static_cast<std::int64_t>(attackers.size());
  EXPECT_TRUE(WaitFor([&] { return Service(cluster, "handshakes_refused") >= attempts; }, 10000));
  EXPECT_EQ(Service(cluster, "handshakes_refused"), attempts);  // 100 %: no more, no fewer
  for (zmq::socket_t& attacker : attackers) EXPECT_FALSE(Answered(attacker, 10));
  EXPECT_EQ(cluster.WaitDone(job)["state"], "done");
  EXPECT_EQ(Results(cluster.control(), job)["history"], HistoryJson(reference.history));
  const json workers = Workers(cluster.control());
  ASSERT_EQ(workers["workers"].size(), 2u);  // no intruder joined
  for (const json& w : workers["workers"]) EXPECT_EQ(w["key"], w["id"]);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("not admitted"), std::string::npos);
  EXPECT_EQ(log.find("intruder"), std::string::npos);
}

TEST(Security, ReadOnlyClientsMayAskButNotChangeJobs) {
  Cluster cluster("curve-roles");
  cluster.UseKeys({});
  cluster.StartCoordinator();
  const cli::ResolvedControl reader = cluster.ClientAs("reader");
  EXPECT_TRUE(Status(reader, "").contains("jobs"));
  const json refused = [&] {
    wire::ControlRequest request;
    request.mutable_submit()->set_yaml(TestJobYaml(1));
    return Control(reader, request);
  }();
  ASSERT_TRUE(refused.contains("errors")) << refused.dump();
  EXPECT_NE(refused["errors"][0].get<std::string>().find("may only read"), std::string::npos);
  const std::string job = Submit(cluster.control(), TestJobYaml(1));  // the admin may
  EXPECT_FALSE(job.empty());
  wire::ControlRequest cancel;
  cancel.mutable_cancel()->set_job_id(job);
  EXPECT_TRUE(Control(reader, cancel).contains("errors"));
  EXPECT_EQ(Status(cluster.control(), job)["state"], "queued");
  EXPECT_EQ(Service(cluster, "control_refused"), 2);
  // The CLI with the reader's key: status works, submit exits 1 naming the reason.
  const std::string file = (cluster.dir() / "job.yaml").string();
  std::ofstream(file) << TestJobYaml(1);
  const std::string pub = (cluster.dir() / "keys" / "coordinator.pub").string();
  std::ofstream(pub) << "name=coordinator\npublic=" << cluster.CoordinatorPublicKey() << '\n';
  const std::vector<std::string> as_reader = {"--control", reader.endpoint, "--secret-key",
                                              cluster.SecretKey("reader"), "--coordinator-key", pub};
  std::vector<std::string> status = {GALIMO_BINARY, "status"};
  status.insert(status.end(), as_reader.begin(), as_reader.end());
  EXPECT_EQ(WaitExit(cluster.Start(status, "cli-status"), 10000), 0) << ReadText(cluster.Log("cli-status"));
  std::vector<std::string> submit = {GALIMO_BINARY, "submit", file};
  submit.insert(submit.end(), as_reader.begin(), as_reader.end());
  EXPECT_EQ(WaitExit(cluster.Start(submit, "cli-submit"), 10000), 1);
  EXPECT_NE(ReadText(cluster.Log("cli-submit")).find("may only read"), std::string::npos);
}

// An insider with a valid worker key reads the running task ids (a read-only client may) and
// posts results for them, every attempt number, again and again: none is accepted, each is
// counted, and the history is the reference's.
TEST(Security, ForgedResultsForTasksItDoesNotHoldAreNeverAccepted) {
  const ReferenceRun reference = InProcessRun(TestJobYaml(4));
  Cluster cluster("curve-forger");
  cluster.UseKeys({"w1", "w2", "forger"});
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 60);
  cluster.StartWorker("w2", 60);
  const std::string job = Submit(cluster.control(), TestJobYaml(4));
  zmq::context_t context(1);
  zmq::socket_t forger(context, zmq::socket_type::dealer);
  forger.set(zmq::sockopt::linger, 0);
  wire::MakeCurveClient(forger, {*wire::ReadSecretKey(cluster.SecretKey("forger")),
                                 cluster.CoordinatorPublicKey()});
  forger.connect(cluster.workers());
  forger.send(zmq::buffer(HelloBytes("forger")), zmq::send_flags::none);  // no datasets: no tasks
  const cli::ResolvedControl reader = cluster.ClientAs("reader");
  std::int64_t forged = 0;
  while (!IsFinished(Status(cluster.control(), job))) {
    const json seen = Workers(reader);  // a named copy: the loop below outlives a temporary
    for (const json& w : seen["workers"]) {
      for (const json& task : w["tasks"]) {
        for (int attempt = 1; attempt <= 3; ++attempt) {
          wire::Envelope envelope;
          wire::Result& result = *envelope.mutable_results()->add_results();
          result.set_job_id(job);
          result.set_task_id(task.get<std::uint64_t>());
          result.set_attempt(attempt);
          result.set_worker_id(w["id"].get<std::string>());  // its name, too
          result.set_status(wire::RESULT_STATUS_OK);
          wire::SequenceErrors& errors = *result.mutable_errors();
          errors.set_sequence("04");
          errors.set_has_t_err(true);
          errors.set_t_err_pct(1e-6);  // a "perfect" chromosome
          errors.set_has_ape(true);
          errors.set_ape_rmse_m(1e-6);
          forger.send(zmq::buffer(wire::Encode(envelope)), zmq::send_flags::none);
          ++forged;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(forged, 30);
  EXPECT_TRUE(WaitFor([&] {
    return Service(cluster, "refused_results") + Service(cluster, "late_results") >= forged;
  }, 5000));
  EXPECT_EQ(Service(cluster, "refused_results") + Service(cluster, "late_results"), forged);
  const json results = Results(cluster.control(), job);
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["unique"].get<int>(), int(reference.distinct_evaluations));
}

// A worker with a valid key of its own says hello under the real w1's name, takes tasks and sits
// on them (heartbeats, never a result). The real w1 is not evicted; the impostor's leases expire,
// it is quarantined, its tasks go to the real workers, and the history is exact.
TEST(Security, AnImpostorWithAnotherWorkersNameEvictsNobody) {
  const std::string yaml = "name: impostor\ndataset: kitti\nsequences: ['04', '01']\n"
                           "ga:\n  population: 8\n  generations: 3\n  seed: 4\n"
                           "evaluation:\n  task_timeout_s: 0.5\n  max_attempts: 3\n";
  const ReferenceRun reference = InProcessRun(yaml);
  Cluster cluster("curve-impostor");
  cluster.UseKeys({"w1", "w2", "mallory"});
  cluster.StartCoordinator();
  cluster.StartWorker("w1", 20);
  cluster.StartWorker("w2", 20);
  ASSERT_TRUE(WaitFor([&] { return Workers(cluster.control())["workers"].size() == 2u; }, 10000));
  zmq::context_t context(1);
  zmq::socket_t mallory(context, zmq::socket_type::dealer);
  mallory.set(zmq::sockopt::linger, 0);
  wire::MakeCurveClient(mallory, {*wire::ReadSecretKey(cluster.SecretKey("mallory")),
                                  cluster.CoordinatorPublicKey()});
  mallory.connect(cluster.workers());
  wire::Envelope hello;
  *hello.mutable_hello() = *[&] {
    wire::Envelope e;
    e.ParseFromString(HelloBytes("w1"));
    return e;
  }().mutable_hello();
  wire::DatasetInfo& dataset = *hello.mutable_hello()->add_datasets();
  dataset.set_name("kitti");
  for (const auto& [name, frames] : {std::pair{"04", 271}, std::pair{"01", 1101}, std::pair{"00", 4541}}) {
    wire::SequenceInfo& s = *dataset.add_sequences();
    s.set_name(name);
    s.set_frames(frames);
    s.set_fingerprint("virtual-" + Fnv1aHex(std::string(name) + "=" + std::to_string(frames)));
  }
  mallory.send(zmq::buffer(wire::Encode(hello)), zmq::send_flags::none);
  wire::Envelope ready;
  ready.mutable_ready()->set_free_slots(1);
  mallory.send(zmq::buffer(wire::Encode(ready)), zmq::send_flags::none);
  const std::string job = Submit(cluster.control(), yaml);
  std::atomic<bool> done{false};
  std::thread heartbeats([&] {  // alive, never a result
    wire::Envelope beat;
    beat.mutable_heartbeat();
    const std::string bytes = wire::Encode(beat);
    while (!done) {
      mallory.send(zmq::buffer(bytes), zmq::send_flags::dontwait);
      zmq::message_t ignored;
      while (mallory.recv(ignored, zmq::recv_flags::dontwait)) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(kHeartbeatMs / 2));
    }
  });
  const json status = cluster.WaitDone(job, 60000);
  const json workers = Workers(cluster.control());
  done = true;
  heartbeats.join();
  EXPECT_EQ(status["state"], "done");
  const json results = Results(cluster.control(), job);
  EXPECT_EQ(results["history"], HistoryJson(reference.history));
  EXPECT_EQ(results["evaluations"]["failed"].get<int>(), 0);
  int named_w1 = 0;
  for (const json& w : workers["workers"]) {
    if (w["id"] != "w1") continue;
    ++named_w1;
    if (w["key"] == "mallory") { EXPECT_FALSE(w["last_failure"].is_null()); }
  }
  EXPECT_EQ(named_w1, 2);  // the real one stayed
  EXPECT_GT(cluster.Evaluations("w1"), 0);
  const std::string log = ReadText(cluster.Log("coordinator"));
  EXPECT_NE(log.find("lease expired"), std::string::npos);
  EXPECT_NE(log.find("w1 (key mallory) quarantined"), std::string::npos);
  EXPECT_EQ(log.find("worker w1 removed"), std::string::npos);
}

TEST(Security, WithoutKeysOnlyLoopbackUnlessInsecure) {
  Cluster cluster("insecure");
  const pid_t refused = cluster.Start({GALIMO_BINARY, "coordinator", "--listen", "tcp://lo:*",
                                       "--control", "tcp://127.0.0.1:*", "--state-dir",
                                       cluster.state_dir()},
                                      "refused");
  EXPECT_EQ(WaitExit(refused, 10000), 2);
  EXPECT_NE(ReadText(cluster.Log("refused")).find("reachable from other machines"), std::string::npos);
  const pid_t insecure = cluster.Start({GALIMO_BINARY, "coordinator", "--listen", "tcp://lo:*",
                                        "--control", "tcp://127.0.0.1:*", "--state-dir",
                                        cluster.state_dir(), "--insecure"},
                                       "insecure");
  EXPECT_TRUE(WaitFor([&] { return ReadText(cluster.Log("insecure")).find("--insecure: no keys") != std::string::npos; }, 10000));
  EXPECT_EQ(WaitExit(insecure, 0), -1);  // running
}

}  // namespace
}  // namespace galimo::testing
