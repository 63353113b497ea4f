#pragma once
// The coordinator's durable state: one SQLite database (WAL) under --state-dir (glue).
//
// Tables:
//   jobs          one row per job: the YAML text, the parsed key fields, state, pins, counters
//   generations   one row per completed generation: population, fitness, the GA checkpoint
//   evaluations   the fitness cache: one row per (params, fingerprint, sequence, metric, pipeline)
//   task_results  every final task result of every job (evaluated or failed after max_attempts)
//   trajectories  the estimate and ground truth of final evaluations (keyed like evaluations)
// Writes happen inside Begin()/Commit(); the coordinator counts a result only after Commit()
// returned OK ("committed before it counts"), batching one transaction per event-loop pass.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/status.hpp"
#include "common/evaluation/evaluation.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace galimo {

struct JobRow {
  std::int64_t id = 0;
  std::string name;
  std::string yaml;              // the submitted text, verbatim
  std::string state = "queued";  // queued | running | done | cancelled
  std::string dataset;
  std::string metric;
  std::string fitness;
  int population = 0;
  int generations = 0;           // total generations to run (grows with resume --generations)
  std::string pins_json;         // pinned pipeline hash and fingerprints ("" until pinned)
  std::int64_t parent_id = 0;    // forked from (resume --from-generation), 0 if none
  int fork_generation = -1;
  std::int64_t cache_hits = 0;   // as of the last generation checkpoint
  std::int64_t retried = 0;
  double created_unix_s = 0.0;
  std::string message;           // a note on the job's state for `status` ("" when none)
};

struct GenerationRow {
  std::int64_t job_id = 0;
  int generation = 0;
  std::string ga_state;          // SerializeGaState of the state with this generation pending
  std::string fitness_json;      // fitness of pending() in index order
  double best_fitness = 0.0;
  double mean_fitness = 0.0;
  std::string best_chromosome;
  double finished_unix_s = 0.0;  // when the generation was committed (0: before this was kept)
};

// A final evaluation of one chromosome's parameters on one sequence.
struct StoredEvaluation {
  EvaluationResult result;   // without trajectories (those are stored apart)
  std::string worker_id;
  double total_s = 0.0;      // wall time on the worker [s]
  double finished_unix_s = 0.0;  // when the coordinator accepted it (0: before this was kept)
};

// The trajectories of a final evaluation, packed (wire::PackPoses).
struct StoredTrajectory {
  std::string poses;
  std::string ground_truth;
};

struct EvaluationKey {
  std::string params;        // FormatValues of the decoded parameters
  std::string fingerprint;
  std::string sequence;
  std::string metric;
  std::string pipeline_hash;
  std::string ToString() const;  // the cache's primary key
};

struct TaskResultRow {
  std::int64_t job_id = 0;
  int generation = 0;            // -1: final best / stock evaluations
  std::string params;
  std::string sequence;
  std::uint64_t task_id = 0;
  int attempt = 0;
  std::string source;            // evaluated | quarantined (failed after max_attempts)
  StoredEvaluation evaluation;
};

class StateStore {
 public:
  // Creates DIR and DIR/galimo.sqlite if needed and checks the database's integrity (a corrupt
  // file is an error naming it, never a partial load). `full_sync`: synchronous=FULL (a commit
  // survives a power loss) instead of NORMAL (it survives a killed process). Messages name the
  // file.
  static StatusOr<std::unique_ptr<StateStore>> Open(const std::filesystem::path& dir,
                                                    bool full_sync = false);
  ~StateStore();
  StateStore(const StateStore&) = delete;
  StateStore& operator=(const StateStore&) = delete;

  Status Begin();
  Status Commit();
  Status Rollback();

  // A counter that grows at every coordinator start (task ids embed it, so a result for a task of
  // an earlier run never matches a task of this one).
  StatusOr<std::uint32_t> NextBootEpoch();

  // The loads read every row or fail: an unreadable row is an error naming the file and table.
  StatusOr<std::int64_t> InsertJob(const JobRow& job);
  Status UpdateJob(const JobRow& job);  // state, generations, pins, counters, message
  StatusOr<std::vector<JobRow>> LoadJobs();

  Status PutGeneration(const GenerationRow& row);
  StatusOr<std::vector<GenerationRow>> LoadGenerations(std::int64_t job_id);

  // Appends the evaluation of `key`. The caller puts each key once (the coordinator's cache knows
  // them all): the table has no unique index, since one keyed by these strings made every insert
  // land on a random page, and commits write those pages (docs/design.md, "The fitness cache").
  Status PutEvaluation(const EvaluationKey& key, const StoredEvaluation& evaluation);
  StatusOr<std::map<std::string, StoredEvaluation>> LoadEvaluations();

  Status PutTaskResult(const TaskResultRow& row);

  // Trajectories of final evaluations, keyed like the fitness cache.
  Status PutTrajectory(const EvaluationKey& key, const std::string& poses,
                       const std::string& ground_truth);
  StatusOr<std::set<std::string>> LoadTrajectoryKeys();
  StatusOr<std::optional<StoredTrajectory>> LoadTrajectory(const EvaluationKey& key);
  StatusOr<std::vector<TaskResultRow>> LoadTaskResults(std::int64_t job_id);
  // The same rows one at a time, in order, without holding them all (a job's results can be
  // hundreds of thousands of rows).
  Status ForEachTaskResult(std::int64_t job_id, const std::function<void(TaskResultRow&&)>& visit);

 private:
  StateStore(sqlite3* db, std::filesystem::path file);
  Status CheckIntegrity();
  Status AddColumnIfMissing(const char* table, const std::string& column);
  Status Exec(const char* sql);
  sqlite3_stmt* Prepare(const char* sql);  // cached per SQL text
  Status Step(sqlite3_stmt* statement);    // runs to completion and resets
  Status Error(const std::string& what) const;

  // The end of a read loop: SQLITE_DONE, or an error naming the file and `what`.
  Status Finished(int rc, const char* what) const;

  sqlite3* db_;
  std::filesystem::path file_;
  std::map<const char*, sqlite3_stmt*> statements_;
  std::unique_ptr<class WalCheckpointer> checkpointer_;  // its own connection and thread
};

}  // namespace galimo
