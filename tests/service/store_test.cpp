#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "coordinator/service/state_store.hpp"

namespace galimo {
namespace {

std::filesystem::path TempDir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("galimo-store-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

StoredEvaluation Evaluation(double t_err) {
  StoredEvaluation e;
  e.result.status = EvaluationStatus::kOk;
  e.result.t_err_pct = t_err;
  e.result.frames = 271;
  e.worker_id = "w1";
  e.total_s = 0.5;
  return e;
}

TEST(StateStore, EverythingSurvivesReopening) {
  const auto dir = TempDir("reopen");
  JobRow job;
  job.name = "j";
  job.yaml = "name: j\n";
  job.dataset = "kitti";
  job.metric = "kitti_t_err";
  job.fitness = "inverse_mean_error";
  job.population = 12;
  job.generations = 5;
  const EvaluationKey key{"0.95,400,400,400,0.9", "fp", "04", "kitti_t_err", "analytic-v1"};
  {
    auto store = StateStore::Open(dir);
    ASSERT_TRUE(store.ok()) << store.message();
    EXPECT_EQ(*(*store)->NextBootEpoch(), 1u);
    ASSERT_TRUE((*store)->Begin().ok());
    StatusOr<std::int64_t> id = (*store)->InsertJob(job);
    ASSERT_TRUE(id.ok());
    job.id = *id;
    job.state = "running";
    job.cache_hits = 4;
    ASSERT_TRUE((*store)->UpdateJob(job).ok());
    ASSERT_TRUE((*store)->PutGeneration({job.id, 0, "state-text", "[0.5,0.25]", 0.5, 0.375, "0101"}).ok());
    ASSERT_TRUE((*store)->PutEvaluation(key, Evaluation(1.25)).ok());
    ASSERT_TRUE((*store)->PutTaskResult({job.id, 0, key.params, "04", 9, 2, "evaluated", Evaluation(1.25)}).ok());
    ASSERT_TRUE((*store)->Commit().ok());
    // An uncommitted transaction leaves nothing behind.
    ASSERT_TRUE((*store)->Begin().ok());
    ASSERT_TRUE((*store)->PutEvaluation({"x", "fp", "01", "m", "p"}, Evaluation(9.0)).ok());
    ASSERT_TRUE((*store)->Rollback().ok());
  }
  auto store = StateStore::Open(dir);
  ASSERT_TRUE(store.ok());
  EXPECT_EQ(*(*store)->NextBootEpoch(), 2u);
  const std::vector<JobRow> jobs = *(*store)->LoadJobs();
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].state, "running");
  EXPECT_EQ(jobs[0].cache_hits, 4);
  EXPECT_EQ(jobs[0].yaml, job.yaml);
  const std::vector<GenerationRow> generations = *(*store)->LoadGenerations(job.id);
  ASSERT_EQ(generations.size(), 1u);
  EXPECT_EQ(generations[0].fitness_json, "[0.5,0.25]");
  const auto cache = *(*store)->LoadEvaluations();
  ASSERT_EQ(cache.size(), 1u);
  EXPECT_EQ(cache.at(key.ToString()).result.t_err_pct, 1.25);
  EXPECT_FALSE(cache.at(key.ToString()).result.ape_rmse_m.has_value());
  const std::vector<TaskResultRow> results = *(*store)->LoadTaskResults(job.id);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].task_id, 9u);
  EXPECT_EQ(results[0].attempt, 2);
  EXPECT_EQ(results[0].evaluation.worker_id, "w1");
  std::filesystem::remove_all(dir);
}

// A state directory made before the evaluations table became append-only keeps its unique key:
// the insert of a key it holds is ignored, not an error (docs/design.md, "The fitness cache").
TEST(StateStore, AStoreWithTheOldUniqueKeyStillTakesEvaluations) {
  const auto dir = TempDir("oldkey");
  std::filesystem::create_directories(dir);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open((dir / "galimo.sqlite").c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db,
                         "CREATE TABLE evaluations (key TEXT PRIMARY KEY, params TEXT NOT NULL, "
                         "fingerprint TEXT NOT NULL, sequence TEXT NOT NULL, metric TEXT NOT NULL, "
                         "pipeline_hash TEXT NOT NULL, status TEXT NOT NULL, message TEXT NOT NULL, "
                         "frames INTEGER, segments INTEGER, t_err_pct REAL, r_err_deg_per_m REAL, "
                         "ape_rmse_m REAL, keyframes INTEGER, prior_fallbacks INTEGER, frontend_s REAL, "
                         "backend_s REAL, total_s REAL, worker_id TEXT NOT NULL)",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  const EvaluationKey key{"0.95,400,400,400,0.9", "fp", "04", "kitti_t_err", "limo-v3"};
  {
    auto store = StateStore::Open(dir);
    ASSERT_TRUE(store.ok()) << store.message();
    ASSERT_TRUE((*store)->Begin().ok());
    ASSERT_TRUE((*store)->PutEvaluation(key, Evaluation(0.5)).ok());
    ASSERT_TRUE((*store)->PutEvaluation(key, Evaluation(0.5)).ok());
    ASSERT_TRUE((*store)->Commit().ok());
  }
  auto store = StateStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.message();
  const auto cache = *(*store)->LoadEvaluations();
  ASSERT_EQ(cache.size(), 1u);
  EXPECT_EQ(cache.at(key.ToString()).result.t_err_pct, 0.5);
  std::filesystem::remove_all(dir);
}

// A state DB whose pages are overwritten is a clear error at open naming the file: never a
// partial load of the rows before the damage.
TEST(StateStore, ACorruptDatabaseIsAnErrorNamingTheFile) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("galimo-store-corrupt-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  {
    auto store = StateStore::Open(dir);
    ASSERT_TRUE(store.ok());
    ASSERT_TRUE((*store)->Begin().ok());
    for (int i = 0; i < 400; ++i) {
      ASSERT_TRUE((*store)->PutEvaluation({"p" + std::to_string(i), "fp", "04", "m", "h"},
                                          Evaluation(1.0 + i)).ok());
    }
    ASSERT_TRUE((*store)->Commit().ok());
  }
  const std::filesystem::path file = dir / "galimo.sqlite";
  for (const char* suffix : {"-wal", "-shm"}) std::filesystem::remove(file.string() + suffix);
  ASSERT_GT(std::filesystem::file_size(file), 8192u);
  {
    std::fstream db(file, std::ios::in | std::ios::out | std::ios::binary);
    db.seekp(4096);  // every page after the first (the header stays: it is still SQLite)
    const std::string garbage(std::filesystem::file_size(file) - 4096, '\x5a');
    db.write(garbage.data(), static_cast<std::streamsize>(garbage.size()));
  }
  auto store = StateStore::Open(dir);
  ASSERT_FALSE(store.ok());
  EXPECT_NE(store.message().find(file.string()), std::string::npos) << store.message();
  EXPECT_NE(store.message().find("corrupt"), std::string::npos) << store.message();
  std::filesystem::remove_all(dir);
}

// The commits only note the WAL's size; the checkpoints that copy it into the database file run on
// the store's own thread. Without them (the automatic checkpoint is off) every commit would stay in
// the WAL and the database file would not grow.
TEST(StateStore, TheWriteAheadLogIsCheckpointedOffTheCommittingThread) {
  const auto dir = TempDir("checkpoint");
  auto store = StateStore::Open(dir);
  ASSERT_TRUE(store.ok()) << store.message();
  const auto db_size = [&] { return std::filesystem::file_size(dir / "galimo.sqlite"); };
  const auto empty_size = db_size();
  StoredEvaluation e = Evaluation(1.0);
  e.result.message = std::string(3000, 'x');  // about a page per row
  for (int i = 0; i < 3000; ++i) {  // 3 x SQLite's 1000-page checkpoint threshold
    ASSERT_TRUE((*store)->Begin().ok());
    ASSERT_TRUE((*store)->PutTaskResult({1, 0, "p" + std::to_string(i), "04", std::uint64_t(i), 1, "evaluated", e}).ok());
    ASSERT_TRUE((*store)->Commit().ok());
  }
  for (int wait = 0; wait < 100 && db_size() < empty_size + 2'000'000; ++wait) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_GE(db_size(), empty_size + 2'000'000) << "the WAL was not checkpointed into the database file";
  store->reset();
  std::filesystem::remove_all(dir);
}

TEST(StateStore, UnwritableDirectoryIsAnError) {
  auto store = StateStore::Open("/proc/galimo-cannot-exist");
  EXPECT_FALSE(store.ok());
}

}  // namespace
}  // namespace galimo
