#pragma once
// One tuning job inside the coordinator: its GA, the evaluations ("units") its current step
// needs, and the queue of those still to dispatch. No sockets and no SQLite here: the coordinator
// (coordinator.cpp) moves units between the queue, the workers and the store.
//
// A unit is one parameter set on one sequence. Individuals with the same decoded parameters share
// a unit, so a chromosome appearing twice in a generation is evaluated once; units already in the
// fitness cache are final as soon as they are built.

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "coordinator/ga/ga_engine.hpp"
#include "coordinator/service/job_spec.hpp"
#include "coordinator/service/state_store.hpp"

namespace galimo {

using Clock = std::chrono::steady_clock;

// What a job fixed the first time a worker could serve it: the evaluator's pipeline hash and the
// fingerprint and frame count of every sequence. Workers that differ get none of its tasks.
struct JobPins {
  std::string pipeline_hash;
  std::map<std::string, std::string> fingerprints;  // sequence -> fingerprint
  std::map<std::string, int> frames;                // sequence -> frame count
  std::string ToJson() const;
  static std::optional<JobPins> FromJson(const std::string& text);
};

struct Unit {
  std::string key;          // params|sequence, unique within the job's current step
  std::string params_key;   // FormatValues(params)
  std::string evaluation_key;  // EvaluationKey::ToString() under the job's pins: the cache's key
  LimoParams params;
  std::string chromosome;   // the first individual's chromosome ("" for the stock parameters)
  int individual = -1;      // the first individual's index (-1 in the final step)
  std::string sequence;
  int frames = 0;
  bool with_poses = false;  // a final evaluation of best or stock: its trajectories are stored
  // Dispatch state.
  std::uint64_t task_id = 0;
  int attempt = 0;           // leases so far (a result must name the current one)
  int failures = 0;          // leases lost (dead worker, expired lease) or timed out: after the
                             // job's max_attempts the unit is final as failed
  std::set<std::string> errored_on;  // worker identities that failed it for machine reasons
  std::set<std::string> holders;     // routing ids that ever held its lease (to tell late results)
  bool final = false;
  bool queued = false;
  std::string worker;        // routing id of the worker holding the current lease
  Clock::time_point dispatched_at{};
  Clock::time_point deadline{};
  std::optional<StoredEvaluation> evaluation;  // set when final
};

enum class JobPhase { kGa, kFinal, kStopped };

// A unit's parameters with what they stand for, to build units from.
struct Candidate {
  LimoParams params;
  std::string chromosome;
  int individual = -1;
  bool with_poses = false;
};

// The values of the sensitivity sweep of parameter `param` (ReportOptions::sensitivity_points
// evenly spaced over its range, on its step).
std::vector<double> SweepValues(int param, int points);

// `around` with parameter `param` set to `value`.
LimoParams WithValue(const LimoParams& around, int param, double value);

class Job {
 public:
  // Returns a final evaluation for a unit key if one is known (own results, then the cache).
  // `hit` says whether it counts as a cache hit (false: this job evaluated it for this step).
  using Lookup = std::function<std::optional<StoredEvaluation>(const Unit& unit, bool* hit)>;

  Job(JobRow row, JobSpec spec, GaEngine ga);

  JobRow& row() { return row_; }
  const JobRow& row() const { return row_; }
  const JobSpec& spec() const { return spec_; }
  std::string id() const { return std::to_string(row_.id); }
  GaEngine& ga() { return ga_; }
  const GaEngine& ga() const { return ga_; }
  JobPhase phase() const { return phase_; }
  int step_generation() const { return phase_ == JobPhase::kFinal ? -1 : ga_.generation(); }
  bool running() const { return row_.state == "running" || row_.state == "queued"; }

  const std::optional<JobPins>& pins() const { return pins_; }
  void set_pins(JobPins pins) { pins_ = std::move(pins); }
  // Every sequence the job evaluates: fitness sequences, then holdout.
  std::vector<std::string> AllSequences() const;

  // Builds the units of the current GA generation (or of the final step) and queues those the
  // lookup cannot resolve, longest sequence first. A generation step also evaluates the best so
  // far on the holdout sequences when the report asks for it (ReportOptions::holdout_every); the
  // final step evaluates best and stock everywhere with their trajectories, and the sensitivity
  // sweep. Precondition: pins() set.
  void BuildGenerationUnits(const Lookup& lookup);
  void BuildFinalUnits(const Lookup& lookup);
  void Stop() {
    phase_ = JobPhase::kStopped;
    units_.clear();
    queue_.clear();
    final_units_ = 0;
    queued_units_ = 0;
  }

  // The next queued unit (skipping ones finalised meanwhile), or nullptr.
  Unit* PopQueued();
  void Requeue(Unit& unit);  // at the front: a lost task is redone first
  void Take(Unit& unit);     // leased without PopQueued (a reconnecting worker kept it)
  void Defer(Unit& unit);    // at the back: another job is evaluating the same thing
  bool has_queued() const { return !queue_.empty(); }
  Unit* FindUnit(const std::string& key);
  // The fitness cache's key of `unit` under the job's pins. Precondition: pins() set.
  EvaluationKey KeyOf(const Unit& unit) const {
    return {unit.params_key, pins_->fingerprints.at(unit.sequence), unit.sequence, spec_.metric,
            pins_->pipeline_hash};
  }
  // By key, hashed: found for every dispatch and result. No one relies on their order.
  using Units = std::unordered_map<std::string, Unit>;
  Units& units() { return units_; }
  const Units& units() const { return units_; }

  bool StepComplete() const { return final_units_ == units_.size() && !units_.empty(); }
  void MarkFinal(Unit& unit, StoredEvaluation evaluation);
  // Final from the cache after it was queued (another job evaluated it meanwhile): a cache hit.
  void MarkCached(Unit& unit, StoredEvaluation evaluation) {
    ++step_cache_hits_;
    MarkFinal(unit, std::move(evaluation));
  }

  // Fitness of ga().pending() in index order, from the final units. Precondition: StepComplete().
  std::vector<double> GenerationFitness() const;
  // The fitness of `params` over the fitness sequences from `errors` (nullopt entries failed).
  double FitnessOf(const std::vector<std::optional<double>>& errors) const;
  std::optional<double> MetricOf(const StoredEvaluation& evaluation) const;

  std::int64_t step_cache_hits() const { return step_cache_hits_; }
  int queued_count() const { return static_cast<int>(queued_units_); }
  int running_count() const;
  int done_count() const { return static_cast<int>(final_units_); }

  // The best individual over the whole history (ties: the earliest generation).
  std::optional<GenerationSummary> BestEver() const;

  // Completion times of recent units, for the status rate.
  std::deque<Clock::time_point>& recent_completions() { return recent_completions_; }

 private:
  void AddCandidate(const Candidate& candidate, const std::string& sequence, const Lookup& lookup);
  void StartStep(JobPhase phase);
  void SortQueue();

  JobRow row_;
  JobSpec spec_;
  GaEngine ga_;
  JobPhase phase_ = JobPhase::kGa;
  std::optional<JobPins> pins_;
  Units units_;  // a Unit stays where it is until the step ends (leases point at it by key)
  std::vector<std::string> individual_params_;  // params key per pending individual
  std::deque<std::string> queue_;
  std::size_t final_units_ = 0;
  std::size_t queued_units_ = 0;  // units with queued == true
  std::int64_t step_cache_hits_ = 0;
  std::deque<Clock::time_point> recent_completions_;
};

std::string UnitKey(const std::string& params_key, const std::string& sequence);

}  // namespace galimo
