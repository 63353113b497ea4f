#include "coordinator/service/state_store.hpp"

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>

#include <sqlite3.h>
#include <spdlog/spdlog.h>

namespace galimo {
namespace {

constexpr const char* kSchema = R"sql(
PRAGMA journal_mode = WAL;
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS jobs (
  id INTEGER PRIMARY KEY AUTOINCREMENT, name TEXT NOT NULL, yaml TEXT NOT NULL,
  state TEXT NOT NULL, dataset TEXT NOT NULL, metric TEXT NOT NULL, fitness TEXT NOT NULL,
  population INTEGER NOT NULL, generations INTEGER NOT NULL, pins TEXT NOT NULL,
  parent_id INTEGER NOT NULL, fork_generation INTEGER NOT NULL, cache_hits INTEGER NOT NULL,
  retried INTEGER NOT NULL, created_unix_s REAL NOT NULL, message TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS generations (
  job_id INTEGER NOT NULL, generation INTEGER NOT NULL, ga_state TEXT NOT NULL,
  fitness TEXT NOT NULL, best_fitness REAL NOT NULL, mean_fitness REAL NOT NULL,
  best_chromosome TEXT NOT NULL, PRIMARY KEY (job_id, generation));
CREATE TABLE IF NOT EXISTS evaluations (
  key TEXT NOT NULL, params TEXT NOT NULL, fingerprint TEXT NOT NULL, sequence TEXT NOT NULL,
  metric TEXT NOT NULL, pipeline_hash TEXT NOT NULL, status TEXT NOT NULL, message TEXT NOT NULL,
  frames INTEGER, segments INTEGER, t_err_pct REAL, r_err_deg_per_m REAL, ape_rmse_m REAL,
  keyframes INTEGER, prior_fallbacks INTEGER, frontend_s REAL, backend_s REAL, total_s REAL,
  worker_id TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS task_results (
  job_id INTEGER NOT NULL, generation INTEGER NOT NULL, params TEXT NOT NULL,
  sequence TEXT NOT NULL, task_id INTEGER NOT NULL, attempt INTEGER NOT NULL,
  source TEXT NOT NULL, status TEXT NOT NULL, message TEXT NOT NULL,
  frames INTEGER, segments INTEGER, t_err_pct REAL, r_err_deg_per_m REAL, ape_rmse_m REAL,
  keyframes INTEGER, prior_fallbacks INTEGER, frontend_s REAL, backend_s REAL, total_s REAL,
  worker_id TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS task_results_job ON task_results (job_id);
CREATE TABLE IF NOT EXISTS trajectories (
  key TEXT PRIMARY KEY, poses BLOB NOT NULL, ground_truth BLOB NOT NULL);
)sql";

// Columns added after the first release, for state dirs made before them.
constexpr std::pair<const char*, const char*> kAddedColumns[] = {
    {"evaluations", "finished_unix_s REAL"}, {"task_results", "finished_unix_s REAL"},
    {"generations", "finished_unix_s REAL"}};

void BindText(sqlite3_stmt* s, int i, const std::string& text) {
  sqlite3_bind_text(s, i, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
}

void BindOptional(sqlite3_stmt* s, int i, const std::optional<double>& v) {
  if (v) sqlite3_bind_double(s, i, *v); else sqlite3_bind_null(s, i);
}

std::string ColumnText(sqlite3_stmt* s, int i) {
  const unsigned char* text = sqlite3_column_text(s, i);
  return text ? std::string(reinterpret_cast<const char*>(text)) : std::string();
}

std::optional<double> ColumnOptional(sqlite3_stmt* s, int i) {
  if (sqlite3_column_type(s, i) == SQLITE_NULL) return std::nullopt;
  return sqlite3_column_double(s, i);
}

// Binds status, message and the 11 measurement columns, then worker_id, from index `first`.
void BindEvaluation(sqlite3_stmt* s, int first, const StoredEvaluation& e) {
  const EvaluationResult& r = e.result;
  BindText(s, first, std::string(NameOf(kEvaluationStatusNames, r.status)));
  BindText(s, first + 1, r.message);
  sqlite3_bind_int(s, first + 2, r.frames);
  sqlite3_bind_int(s, first + 3, r.segments);
  BindOptional(s, first + 4, r.t_err_pct);
  BindOptional(s, first + 5, r.r_err_deg_per_m);
  BindOptional(s, first + 6, r.ape_rmse_m);
  sqlite3_bind_int(s, first + 7, r.keyframes);
  sqlite3_bind_int(s, first + 8, r.prior_fallbacks);
  sqlite3_bind_double(s, first + 9, r.frontend_s);
  sqlite3_bind_double(s, first + 10, r.backend_s);
  sqlite3_bind_double(s, first + 11, e.total_s);
  BindText(s, first + 12, e.worker_id);
  sqlite3_bind_double(s, first + 13, e.finished_unix_s);
}

StoredEvaluation ColumnEvaluation(sqlite3_stmt* s, int first) {
  StoredEvaluation e;
  EvaluationResult& r = e.result;
  const StatusOr<EvaluationStatus> status =
      ParseEnum(kEvaluationStatusNames, ColumnText(s, first), "evaluation status");
  r.status = status.ok() ? *status : EvaluationStatus::kFailed;
  r.message = ColumnText(s, first + 1);
  r.frames = sqlite3_column_int(s, first + 2);
  r.segments = sqlite3_column_int(s, first + 3);
  r.t_err_pct = ColumnOptional(s, first + 4);
  r.r_err_deg_per_m = ColumnOptional(s, first + 5);
  r.ape_rmse_m = ColumnOptional(s, first + 6);
  r.keyframes = sqlite3_column_int(s, first + 7);
  r.prior_fallbacks = sqlite3_column_int(s, first + 8);
  r.frontend_s = sqlite3_column_double(s, first + 9);
  r.backend_s = sqlite3_column_double(s, first + 10);
  e.total_s = sqlite3_column_double(s, first + 11);
  e.worker_id = ColumnText(s, first + 12);
  e.finished_unix_s = sqlite3_column_double(s, first + 13);
  return e;
}

constexpr const char* kEvaluationColumns =
    "status, message, frames, segments, t_err_pct, r_err_deg_per_m, ape_rmse_m, keyframes, "
    "prior_fallbacks, frontend_s, backend_s, total_s, worker_id, finished_unix_s";

}  // namespace

std::string EvaluationKey::ToString() const {
  return params + "|" + fingerprint + "|" + sequence + "|" + metric + "|" + pipeline_hash;
}

// Checkpoints of the write-ahead log, on a thread of their own. SQLite's automatic checkpoint
// runs inside the COMMIT that crosses 1000 WAL pages, copying those pages into the database file
// (and, with synchronous=NORMAL, syncing both) on the coordinator's event loop: a stall of
// milliseconds at every few hundred results, the dispatch latency's p99. Here the commit only
// notes the WAL's size (sqlite3_wal_hook, which replaces the automatic checkpoint) and a second
// connection runs PASSIVE checkpoints, which never wait for or block the writer (SQLite,
// "Write-Ahead Logging", section "Checkpointing"). What survives a crash or a power loss is as
// before: the WAL holds every commit until a checkpoint has copied it.
class WalCheckpointer {
 public:
  static constexpr int kPages = 1000;  // SQLite's default auto-checkpoint threshold

  static std::unique_ptr<WalCheckpointer> Start(const std::filesystem::path& file, sqlite3* writer) {
    sqlite3* db = nullptr;
    // A connection knows the file is in WAL mode (and checkpoints it) only once it has read it.
    if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK ||
        sqlite3_exec(db, "PRAGMA journal_mode = WAL", nullptr, nullptr, nullptr) != SQLITE_OK) {
      spdlog::warn("{}: no checkpoint connection ({}): the WAL is checkpointed on commit",
                   file.string(), db ? sqlite3_errmsg(db) : "out of memory");
      sqlite3_close(db);
      return nullptr;
    }
    std::unique_ptr<WalCheckpointer> checkpointer(new WalCheckpointer(db, file));
    sqlite3_wal_hook(writer, &WalCheckpointer::OnCommit, checkpointer.get());
    checkpointer->thread_ = std::thread([c = checkpointer.get()] { c->Loop(); });
    return checkpointer;
  }

  ~WalCheckpointer() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
    sqlite3_close(db_);
  }

 private:
  WalCheckpointer(sqlite3* db, std::filesystem::path file) : db_(db), file_(std::move(file)) {}

  static int OnCommit(void* self, sqlite3*, const char*, int wal_pages) {
    if (wal_pages >= kPages) {
      auto* c = static_cast<WalCheckpointer*>(self);
      {
        std::lock_guard<std::mutex> lock(c->mutex_);
        c->due_ = true;
      }
      c->wake_.notify_one();
    }
    return SQLITE_OK;
  }

  void Loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      wake_.wait(lock, [this] { return stop_ || due_; });
      if (stop_) return;
      due_ = false;
      lock.unlock();
      const int rc = sqlite3_wal_checkpoint_v2(db_, nullptr, SQLITE_CHECKPOINT_PASSIVE, nullptr, nullptr);
      if (rc != SQLITE_OK && rc != SQLITE_BUSY) {
        // E.g. a full disk: the WAL keeps every commit meanwhile; the next one that fails stops
        // the coordinator (Coordinator::Impl::Pass). Said once per kind of failure in a row.
        if (rc != last_error_) spdlog::warn("{}: WAL checkpoint failed: {}", file_.string(), sqlite3_errmsg(db_));
      }
      last_error_ = rc;
      lock.lock();
    }
  }

  sqlite3* db_;
  std::filesystem::path file_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool due_ = false, stop_ = false;
  int last_error_ = SQLITE_OK;
  std::thread thread_;
};

StatusOr<std::unique_ptr<StateStore>> StateStore::Open(const std::filesystem::path& dir,
                                                       bool full_sync) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::Error("state dir " + dir.string() + ": " + ec.message());
  const std::filesystem::path file = dir / "galimo.sqlite";
  sqlite3* db = nullptr;
  if (sqlite3_open(file.c_str(), &db) != SQLITE_OK) {
    const std::string why = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return Status::Error(file.string() + ": " + why);
  }
  std::unique_ptr<StateStore> store(new StateStore(db, file));
  sqlite3_busy_timeout(db, 5000);
  if (Status intact = store->CheckIntegrity(); !intact.ok()) return intact;
  const Status schema = store->Exec(kSchema);
  if (!schema.ok()) return schema;
  for (const auto& [table, column] : kAddedColumns) {
    if (Status added = store->AddColumnIfMissing(table, column); !added.ok()) return added;
  }
  if (Status sync = store->Exec(full_sync ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
      !sync.ok()) {
    return sync;
  }
  store->checkpointer_ = WalCheckpointer::Start(file, db);
  return store;
}

// PRAGMA quick_check: every page and index entry readable and consistent (O(size), fast enough at
// start). Anything but "ok" names the file and the first problem.
Status StateStore::CheckIntegrity() {
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_, "PRAGMA quick_check", -1, &s, nullptr) != SQLITE_OK) {
    const Status error = Error("not a readable SQLite database");
    sqlite3_finalize(s);
    return error;
  }
  const int rc = sqlite3_step(s);
  const std::string verdict = rc == SQLITE_ROW ? ColumnText(s, 0) : sqlite3_errmsg(db_);
  sqlite3_finalize(s);
  if (verdict == "ok") return Status::Ok();
  return Status::Error(file_.string() + ": the state database is corrupt (" + verdict +
                       "); it is left as it is: restore a backup or start with another --state-dir");
}

// ALTER TABLE ADD COLUMN unless `table` has it (PRAGMA table_info).
Status StateStore::AddColumnIfMissing(const char* table, const std::string& column) {
  const std::string name = column.substr(0, column.find(' '));
  sqlite3_stmt* s = nullptr;
  const std::string info = std::string("PRAGMA table_info(") + table + ")";
  if (sqlite3_prepare_v2(db_, info.c_str(), -1, &s, nullptr) != SQLITE_OK) return Error(info);
  bool present = false;
  while (sqlite3_step(s) == SQLITE_ROW) present = present || ColumnText(s, 1) == name;
  sqlite3_finalize(s);
  if (present) return Status::Ok();
  return Exec(("ALTER TABLE " + std::string(table) + " ADD COLUMN " + column).c_str());
}

Status StateStore::PutTrajectory(const EvaluationKey& key, const std::string& poses,
                                 const std::string& ground_truth) {
  sqlite3_stmt* s = Prepare(
      "INSERT OR REPLACE INTO trajectories (key, poses, ground_truth) VALUES (?1, ?2, ?3)");
  if (!s) return Error("preparing trajectory insert");
  BindText(s, 1, key.ToString());
  sqlite3_bind_blob(s, 2, poses.data(), static_cast<int>(poses.size()), SQLITE_TRANSIENT);
  sqlite3_bind_blob(s, 3, ground_truth.data(), static_cast<int>(ground_truth.size()), SQLITE_TRANSIENT);
  return Step(s);
}

StatusOr<std::set<std::string>> StateStore::LoadTrajectoryKeys() {
  std::set<std::string> keys;
  sqlite3_stmt* s = Prepare("SELECT key FROM trajectories");
  if (!s) return Error("preparing the trajectory keys query");
  int rc = SQLITE_DONE;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) keys.insert(ColumnText(s, 0));
  const Status finished = Finished(rc, "table trajectories");
  sqlite3_reset(s);
  if (!finished.ok()) return finished;
  return keys;
}

StatusOr<std::optional<StoredTrajectory>> StateStore::LoadTrajectory(const EvaluationKey& key) {
  sqlite3_stmt* s = Prepare("SELECT poses, ground_truth FROM trajectories WHERE key = ?1");
  if (!s) return Error("preparing the trajectory query");
  BindText(s, 1, key.ToString());
  std::optional<StoredTrajectory> found;
  const int rc = sqlite3_step(s);
  if (rc == SQLITE_ROW) {
    auto blob = [s](int column) {
      const char* data = static_cast<const char*>(sqlite3_column_blob(s, column));
      return std::string(data ? data : "", static_cast<std::size_t>(sqlite3_column_bytes(s, column)));
    };
    found = StoredTrajectory{blob(0), blob(1)};
  }
  const Status finished = rc == SQLITE_ROW ? Status::Ok() : Finished(rc, "table trajectories");
  sqlite3_reset(s);
  sqlite3_clear_bindings(s);
  if (!finished.ok()) return finished;
  return found;
}

Status StateStore::Finished(int rc, const char* what) const {
  if (rc == SQLITE_DONE) return Status::Ok();
  return Error(std::string("reading ") + what);
}

StateStore::StateStore(sqlite3* db, std::filesystem::path file) : db_(db), file_(std::move(file)) {}

StateStore::~StateStore() {
  checkpointer_.reset();  // its thread and connection end before the writer's
  for (auto& [sql, statement] : statements_) sqlite3_finalize(statement);
  sqlite3_close(db_);
}

Status StateStore::Error(const std::string& what) const {
  return Status::Error(file_.string() + ": " + what + ": " + sqlite3_errmsg(db_));
}

Status StateStore::Exec(const char* sql) {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string why = message ? message : "unknown error";
    sqlite3_free(message);
    return Status::Error(file_.string() + ": " + why);
  }
  return Status::Ok();
}

sqlite3_stmt* StateStore::Prepare(const char* sql) {
  auto it = statements_.find(sql);
  if (it != statements_.end()) return it->second;
  sqlite3_stmt* statement = nullptr;
  if (sqlite3_prepare_v2(db_, sql, -1, &statement, nullptr) != SQLITE_OK) return nullptr;
  statements_[sql] = statement;
  return statement;
}

Status StateStore::Step(sqlite3_stmt* statement) {
  const int rc = sqlite3_step(statement);
  const Status outcome = rc == SQLITE_DONE || rc == SQLITE_ROW ? Status::Ok() : Error("write failed");
  sqlite3_reset(statement);
  sqlite3_clear_bindings(statement);
  return outcome;
}

Status StateStore::Commit() {
  if (Status committed = Exec("COMMIT"); !committed.ok()) {
    (void)Exec("ROLLBACK");  // leave no transaction open after a failed commit
    return Status::Error(committed.message() + " (the changes of this pass were not stored)");
  }
  return Status::Ok();
}

Status StateStore::Begin() { return Exec("BEGIN IMMEDIATE"); }
Status StateStore::Rollback() { return Exec("ROLLBACK"); }

StatusOr<std::uint32_t> StateStore::NextBootEpoch() {
  const Status updated = Exec(
      "INSERT INTO meta (key, value) VALUES ('boot_epoch', '1') ON CONFLICT(key) DO UPDATE SET "
      "value = CAST(value AS INTEGER) + 1");
  if (!updated.ok()) return updated;
  sqlite3_stmt* s = Prepare("SELECT value FROM meta WHERE key = 'boot_epoch'");
  if (!s || sqlite3_step(s) != SQLITE_ROW) return Error("reading boot_epoch");
  const auto epoch = static_cast<std::uint32_t>(std::stoul(ColumnText(s, 0)));
  sqlite3_reset(s);
  return epoch;
}

namespace {
constexpr const char* kInsertJob =
    "INSERT INTO jobs (name, yaml, state, dataset, metric, fitness, population, generations, pins, "
    "parent_id, fork_generation, cache_hits, retried, created_unix_s, message) "
    "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)";
constexpr const char* kUpdateJob =
    "UPDATE jobs SET state = ?2, generations = ?3, pins = ?4, cache_hits = ?5, retried = ?6, "
    "message = ?7 WHERE id = ?1";
constexpr const char* kSelectJobs =
    "SELECT id, name, yaml, state, dataset, metric, fitness, population, generations, pins, "
    "parent_id, fork_generation, cache_hits, retried, created_unix_s, message FROM jobs "
    "ORDER BY id";
}  // namespace

StatusOr<std::int64_t> StateStore::InsertJob(const JobRow& job) {
  sqlite3_stmt* s = Prepare(kInsertJob);
  if (!s) return Error("preparing job insert");
  BindText(s, 1, job.name);
  BindText(s, 2, job.yaml);
  BindText(s, 3, job.state);
  BindText(s, 4, job.dataset);
  BindText(s, 5, job.metric);
  BindText(s, 6, job.fitness);
  sqlite3_bind_int(s, 7, job.population);
  sqlite3_bind_int(s, 8, job.generations);
  BindText(s, 9, job.pins_json);
  sqlite3_bind_int64(s, 10, job.parent_id);
  sqlite3_bind_int(s, 11, job.fork_generation);
  sqlite3_bind_int64(s, 12, job.cache_hits);
  sqlite3_bind_int64(s, 13, job.retried);
  sqlite3_bind_double(s, 14, job.created_unix_s);
  BindText(s, 15, job.message);
  const Status stepped = Step(s);
  if (!stepped.ok()) return stepped;
  return static_cast<std::int64_t>(sqlite3_last_insert_rowid(db_));
}

Status StateStore::UpdateJob(const JobRow& job) {
  sqlite3_stmt* s = Prepare(kUpdateJob);
  if (!s) return Error("preparing job update");
  sqlite3_bind_int64(s, 1, job.id);
  BindText(s, 2, job.state);
  sqlite3_bind_int(s, 3, job.generations);
  BindText(s, 4, job.pins_json);
  sqlite3_bind_int64(s, 5, job.cache_hits);
  sqlite3_bind_int64(s, 6, job.retried);
  BindText(s, 7, job.message);
  return Step(s);
}

StatusOr<std::vector<JobRow>> StateStore::LoadJobs() {
  std::vector<JobRow> jobs;
  sqlite3_stmt* s = Prepare(kSelectJobs);
  if (!s) return Error("preparing the jobs query");
  int rc = SQLITE_DONE;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    JobRow j;
    j.id = sqlite3_column_int64(s, 0);
    j.name = ColumnText(s, 1);
    j.yaml = ColumnText(s, 2);
    j.state = ColumnText(s, 3);
    j.dataset = ColumnText(s, 4);
    j.metric = ColumnText(s, 5);
    j.fitness = ColumnText(s, 6);
    j.population = sqlite3_column_int(s, 7);
    j.generations = sqlite3_column_int(s, 8);
    j.pins_json = ColumnText(s, 9);
    j.parent_id = sqlite3_column_int64(s, 10);
    j.fork_generation = sqlite3_column_int(s, 11);
    j.cache_hits = sqlite3_column_int64(s, 12);
    j.retried = sqlite3_column_int64(s, 13);
    j.created_unix_s = sqlite3_column_double(s, 14);
    j.message = ColumnText(s, 15);
    jobs.push_back(std::move(j));
  }
  const Status finished = Finished(rc, "table jobs");
  sqlite3_reset(s);
  if (!finished.ok()) return finished;
  return jobs;
}

Status StateStore::PutGeneration(const GenerationRow& row) {
  sqlite3_stmt* s = Prepare(
      "INSERT OR REPLACE INTO generations (job_id, generation, ga_state, fitness, best_fitness, "
      "mean_fitness, best_chromosome, finished_unix_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  if (!s) return Error("preparing generation insert");
  sqlite3_bind_int64(s, 1, row.job_id);
  sqlite3_bind_int(s, 2, row.generation);
  BindText(s, 3, row.ga_state);
  BindText(s, 4, row.fitness_json);
  sqlite3_bind_double(s, 5, row.best_fitness);
  sqlite3_bind_double(s, 6, row.mean_fitness);
  BindText(s, 7, row.best_chromosome);
  sqlite3_bind_double(s, 8, row.finished_unix_s);
  return Step(s);
}

StatusOr<std::vector<GenerationRow>> StateStore::LoadGenerations(std::int64_t job_id) {
  std::vector<GenerationRow> rows;
  sqlite3_stmt* s = Prepare(
      "SELECT job_id, generation, ga_state, fitness, best_fitness, mean_fitness, best_chromosome, "
      "finished_unix_s FROM generations WHERE job_id = ?1 ORDER BY generation");
  if (!s) return Error("preparing the generations query");
  sqlite3_bind_int64(s, 1, job_id);
  int rc = SQLITE_DONE;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    GenerationRow r;
    r.job_id = sqlite3_column_int64(s, 0);
    r.generation = sqlite3_column_int(s, 1);
    r.ga_state = ColumnText(s, 2);
    r.fitness_json = ColumnText(s, 3);
    r.best_fitness = sqlite3_column_double(s, 4);
    r.mean_fitness = sqlite3_column_double(s, 5);
    r.best_chromosome = ColumnText(s, 6);
    r.finished_unix_s = sqlite3_column_double(s, 7);
    rows.push_back(std::move(r));
  }
  const Status finished = Finished(rc, "table generations");
  sqlite3_reset(s);
  if (!finished.ok()) return finished;
  return rows;
}

Status StateStore::PutEvaluation(const EvaluationKey& key, const StoredEvaluation& evaluation) {
  // OR IGNORE: the key of a store made before the table became append-only is unique.
  sqlite3_stmt* s = Prepare(
      "INSERT OR IGNORE INTO evaluations (key, params, fingerprint, sequence, metric, "
      "pipeline_hash, status, message, frames, segments, t_err_pct, r_err_deg_per_m, ape_rmse_m, "
      "keyframes, prior_fallbacks, frontend_s, backend_s, total_s, worker_id, finished_unix_s) "
      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, "
      "?19, ?20)");
  if (!s) return Error("preparing evaluation insert");
  BindText(s, 1, key.ToString());
  BindText(s, 2, key.params);
  BindText(s, 3, key.fingerprint);
  BindText(s, 4, key.sequence);
  BindText(s, 5, key.metric);
  BindText(s, 6, key.pipeline_hash);
  BindEvaluation(s, 7, evaluation);
  return Step(s);
}

StatusOr<std::map<std::string, StoredEvaluation>> StateStore::LoadEvaluations() {
  std::map<std::string, StoredEvaluation> out;
  const std::string sql = std::string("SELECT key, ") + kEvaluationColumns + " FROM evaluations";
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    return Error("preparing the evaluations query");
  }
  int rc = SQLITE_DONE;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) out[ColumnText(s, 0)] = ColumnEvaluation(s, 1);
  const Status finished = Finished(rc, "table evaluations");
  sqlite3_finalize(s);
  if (!finished.ok()) return finished;
  return out;
}

Status StateStore::PutTaskResult(const TaskResultRow& row) {
  sqlite3_stmt* s = Prepare(
      "INSERT INTO task_results (job_id, generation, params, sequence, task_id, attempt, source, "
      "status, message, frames, segments, t_err_pct, r_err_deg_per_m, ape_rmse_m, keyframes, "
      "prior_fallbacks, frontend_s, backend_s, total_s, worker_id, finished_unix_s) VALUES (?1, "
      "?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19, ?20, ?21)");
  if (!s) return Error("preparing task result insert");
  sqlite3_bind_int64(s, 1, row.job_id);
  sqlite3_bind_int(s, 2, row.generation);
  BindText(s, 3, row.params);
  BindText(s, 4, row.sequence);
  sqlite3_bind_int64(s, 5, static_cast<std::int64_t>(row.task_id));
  sqlite3_bind_int(s, 6, row.attempt);
  BindText(s, 7, row.source);
  BindEvaluation(s, 8, row.evaluation);
  return Step(s);
}

StatusOr<std::vector<TaskResultRow>> StateStore::LoadTaskResults(std::int64_t job_id) {
  std::vector<TaskResultRow> rows;
  if (Status read = ForEachTaskResult(job_id, [&rows](TaskResultRow&& r) { rows.push_back(std::move(r)); });
      !read.ok()) {
    return read;
  }
  return rows;
}

Status StateStore::ForEachTaskResult(std::int64_t job_id, const std::function<void(TaskResultRow&&)>& visit) {
  const std::string sql =
      std::string("SELECT generation, params, sequence, task_id, attempt, source, ") +
      kEvaluationColumns + " FROM task_results WHERE job_id = ?1 ORDER BY rowid";
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    return Error("preparing the task results query");
  }
  sqlite3_bind_int64(s, 1, job_id);
  int rc = SQLITE_DONE;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    TaskResultRow r;
    r.job_id = job_id;
    r.generation = sqlite3_column_int(s, 0);
    r.params = ColumnText(s, 1);
    r.sequence = ColumnText(s, 2);
    r.task_id = static_cast<std::uint64_t>(sqlite3_column_int64(s, 3));
    r.attempt = sqlite3_column_int(s, 4);
    r.source = ColumnText(s, 5);
    r.evaluation = ColumnEvaluation(s, 6);
    visit(std::move(r));
  }
  const Status finished = Finished(rc, "table task_results");
  sqlite3_finalize(s);
  return finished;
}

}  // namespace galimo
