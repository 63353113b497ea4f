#include <gtest/gtest.h>

#include "common/random.hpp"
#include "proto/wire.hpp"

namespace galimo::wire {
namespace {

Envelope ValidHello() {
  Envelope e;
  WorkerHello& h = *e.mutable_hello();
  h.set_worker_id("w1");
  h.set_pipeline_hash("analytic-v1");
  h.set_evaluator("analytic");
  h.set_capacity(1);
  DatasetInfo& d = *h.add_datasets();
  d.set_name("kitti");
  SequenceInfo& s = *d.add_sequences();
  s.set_name("04");
  s.set_fingerprint("abc");
  s.set_frames(271);
  return e;
}

Envelope ValidResult() {
  Envelope e;
  EvaluationResult r;
  r.status = EvaluationStatus::kOk;
  r.t_err_pct = 1.5;
  r.ape_rmse_m = 0.25;
  r.frames = 271;
  Result& result = *e.mutable_results()->add_results();
  ResultToWire(r, "04", &result);
  result.set_job_id("1");
  result.set_task_id(7);
  result.set_attempt(1);
  result.set_worker_id("w1");
  return e;
}

TEST(Wire, RoundTripOfValidMessages) {
  for (const Envelope& e : {ValidHello(), ValidResult()}) {
    StatusOr<Envelope> decoded = Decode(Encode(e));
    ASSERT_TRUE(decoded.ok()) << decoded.message();
    EXPECT_TRUE(CheckVersion(*decoded).ok());
    EXPECT_TRUE(ValidateFromWorker(*decoded).ok()) << ValidateFromWorker(*decoded).message();
  }
  const EvaluationResult back = ResultFromWire(ValidResult().results().results(0));
  EXPECT_EQ(back.status, EvaluationStatus::kOk);
  EXPECT_EQ(back.t_err_pct, 1.5);
  EXPECT_EQ(back.ape_rmse_m, 0.25);
  EXPECT_FALSE(back.r_err_deg_per_m.has_value());
  EXPECT_EQ(back.frames, 271);
}

TEST(Wire, MissingFieldsAreNamed) {
  Envelope e = ValidHello();
  e.mutable_hello()->clear_worker_id();
  EXPECT_NE(ValidateFromWorker(e).message().find("worker_id"), std::string::npos);
  e = ValidHello();
  e.mutable_hello()->mutable_datasets(0)->mutable_sequences(0)->set_frames(0);
  EXPECT_NE(ValidateFromWorker(e).message().find("frames"), std::string::npos);
  e = ValidResult();
  e.mutable_results()->mutable_results(0)->set_task_id(0);
  EXPECT_NE(ValidateFromWorker(e).message().find("task_id"), std::string::npos);
  e = ValidResult();
  e.mutable_results()->mutable_results(0)->clear_errors();
  EXPECT_NE(ValidateFromWorker(e).message().find("errors"), std::string::npos);
  e = ValidResult();
  e.mutable_results()->mutable_results(0)->set_status(RESULT_STATUS_UNSPECIFIED);
  EXPECT_FALSE(ValidateFromWorker(e).ok());
  e = ValidResult();
  e.mutable_results()->mutable_results(0)->mutable_errors()->set_t_err_pct(-1.0);
  EXPECT_FALSE(ValidateFromWorker(e).ok());
}

TEST(Wire, WrongDirectionVersionAndSizeAreRefused) {
  Envelope task;
  task.mutable_tasks()->add_tasks()->set_job_id("1");
  EXPECT_FALSE(ValidateFromWorker(task).ok());       // a worker may not send tasks
  EXPECT_FALSE(ValidateFromCoordinator(task).ok());  // and this task lacks fields
  Envelope hello = ValidHello();
  hello.set_protocol_version(kProtocolVersion + 1);
  StatusOr<Envelope> decoded = Decode(hello.SerializeAsString());
  ASSERT_TRUE(decoded.ok());
  EXPECT_NE(CheckVersion(*decoded).message().find("protocol version"), std::string::npos);
  EXPECT_FALSE(Decode(std::string(kMaxMessageBytes + 1, 'x')).ok());
  EXPECT_FALSE(Decode("").ok());  // no body
  EXPECT_FALSE(ValidateControlRequest(ValidHello()).ok());
}

TEST(Wire, TaskParamsAreBoundsChecked) {
  Envelope e;
  Task& t = *e.mutable_tasks()->add_tasks();
  t.set_job_id("1");
  t.set_task_id(3);
  t.set_attempt(1);
  *t.mutable_params() = ToWire(LimoParams{});
  t.set_dataset("kitti");
  t.set_sequence("04");
  t.set_metric("kitti_t_err");
  EXPECT_TRUE(ValidateFromCoordinator(e).ok()) << ValidateFromCoordinator(e).message();
  t.mutable_params()->set_max_number_landmarks_far_bin(5000);
  EXPECT_FALSE(ValidateFromCoordinator(e).ok());
  *t.mutable_params() = ToWire(LimoParams{});
  t.set_metric("rmse");
  EXPECT_FALSE(ValidateFromCoordinator(e).ok());
}

TEST(Wire, BatchesAreBoundedAndKeepTheirOrder) {
  Envelope empty;
  empty.mutable_results();
  EXPECT_FALSE(ValidateFromWorker(empty).ok());  // a batch holds at least one result
  const Result one = ValidResult().results().results(0);
  std::vector<Result> results(kMaxBatch + 1, one);
  for (std::size_t i = 0; i < results.size(); ++i) results[i].set_task_id(i + 1);
  Envelope too_many;
  for (const Result& r : results) *too_many.mutable_results()->add_results() = r;
  EXPECT_NE(ValidateFromWorker(too_many).message().find("more than"), std::string::npos);
  const auto add = [](Envelope& e, const Result& r) { *e.mutable_results()->add_results() = r; };
  std::vector<Envelope> batches = Batches(results, add);
  ASSERT_EQ(batches.size(), 2u);  // cut at kMaxBatch
  EXPECT_EQ(batches[0].results().results_size(), kMaxBatch);
  EXPECT_EQ(batches[1].results().results(0).task_id(), std::uint64_t(kMaxBatch + 1));
  for (const Envelope& batch : batches) EXPECT_TRUE(ValidateFromWorker(batch).ok());
  // Results with large trajectories: cut by size, each batch within the message limit.
  std::vector<Result> heavy(5, one);
  for (Result& r : heavy) r.set_poses(std::string(96 * 3000, 'p'));
  batches = Batches(heavy, add);
  EXPECT_GT(batches.size(), 1u);
  int total = 0;
  for (const Envelope& batch : batches) {
    EXPECT_LE(Encode(batch).size(), kMaxMessageBytes);
    total += batch.results().results_size();
  }
  EXPECT_EQ(total, 5);
}

// Random bytes and random mutations of valid messages never crash decoding or validation.
TEST(Wire, TenThousandMalformedMessagesAreHandled) {
  Rng rng(42);
  const std::string valid = Encode(ValidResult());
  int accepted = 0;
  for (int i = 0; i < 10000; ++i) {
    std::string bytes = (i % 2) ? valid : std::string(rng.UniformIndex(64), '\0');
    for (char& c : bytes) {
      if (i % 2 == 0 || rng.Bernoulli(0.05)) c = static_cast<char>(rng.UniformIndex(256));
    }
    StatusOr<Envelope> decoded = Decode(bytes);
    if (decoded.ok() && CheckVersion(*decoded).ok() && ValidateFromWorker(*decoded).ok()) ++accepted;
  }
  EXPECT_LT(accepted, 10000);
}

}  // namespace
}  // namespace galimo::wire
