#include "coordinator/service/job.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "proto/wire.hpp"

namespace galimo {

std::string UnitKey(const std::string& params_key, const std::string& sequence) {
  return params_key + "|" + sequence;
}

std::string JobPins::ToJson() const {
  nlohmann::json doc;
  doc["pipeline_hash"] = pipeline_hash;
  doc["fingerprints"] = fingerprints;
  doc["frames"] = frames;
  return doc.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::optional<JobPins> JobPins::FromJson(const std::string& text) {
  if (text.empty()) return std::nullopt;
  try {
    const nlohmann::json doc = nlohmann::json::parse(text);
    JobPins pins;
    pins.pipeline_hash = doc.at("pipeline_hash").get<std::string>();
    pins.fingerprints = doc.at("fingerprints").get<std::map<std::string, std::string>>();
    pins.frames = doc.at("frames").get<std::map<std::string, int>>();
    return pins;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

Job::Job(JobRow row, JobSpec spec, GaEngine ga)
    : row_(std::move(row)), spec_(std::move(spec)), ga_(std::move(ga)) {
  if (ga_.done()) phase_ = JobPhase::kFinal;
}

std::vector<std::string> Job::AllSequences() const {
  std::vector<std::string> all = spec_.sequences;
  all.insert(all.end(), spec_.holdout.begin(), spec_.holdout.end());
  return all;
}

std::vector<double> SweepValues(int param, int points) {
  const ParamSpec& spec = kParamTable[param];
  std::vector<double> values;
  for (int i = 0; i < points; ++i) {
    const double raw = spec.min + (spec.max - spec.min) * i / (points - 1);
    values.push_back(std::clamp(std::round(raw / spec.step) * spec.step, spec.min, spec.max));
  }
  return values;
}

LimoParams WithValue(const LimoParams& around, int param, double value) {
  LimoParams params = around;
  kParamTable[param].set(params, value);
  return params;
}

void Job::AddCandidate(const Candidate& candidate, const std::string& sequence,
                       const Lookup& lookup) {
  const std::string params_key = FormatValues(candidate.params);
  const std::string key = UnitKey(params_key, sequence);
  if (units_.count(key)) {
    ++step_cache_hits_;  // an identical parameter set earlier in this step: evaluated once
    return;
  }
  Unit& unit = units_[key];
  unit.with_poses = candidate.with_poses;
  unit.key = key;
  unit.params_key = params_key;
  unit.params = candidate.params;
  unit.chromosome = candidate.chromosome;
  unit.individual = candidate.individual;
  unit.sequence = sequence;
  unit.frames = pins_ ? pins_->frames.at(sequence) : 0;
  if (pins_) unit.evaluation_key = KeyOf(unit).ToString();
  bool hit = false;
  std::optional<StoredEvaluation> known = lookup(unit, &hit);
  if (known) {
    if (hit) ++step_cache_hits_;
    MarkFinal(unit, std::move(*known));
    return;
  }
  unit.queued = true;
  ++queued_units_;
  queue_.push_back(key);
}

void Job::SortQueue() {
  // Longest sequence first (the tail of a generation is then made of short tasks); ties keep the
  // build order (individual index, then sequence order).
  std::vector<std::pair<int, std::string>> by_length;  // one lookup per unit, not per comparison
  by_length.reserve(queue_.size());
  for (std::string& key : queue_) by_length.emplace_back(units_.at(key).frames, std::move(key));
  std::stable_sort(by_length.begin(), by_length.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  queue_.clear();
  for (auto& [frames, key] : by_length) queue_.push_back(std::move(key));
}

// Forgets the previous step's units before a generation or the final evaluation is cut.
void Job::StartStep(JobPhase phase) {
  phase_ = phase;
  units_.clear();
  queue_.clear();
  individual_params_.clear();
  final_units_ = 0;
  queued_units_ = 0;
  step_cache_hits_ = 0;
}

void Job::BuildGenerationUnits(const Lookup& lookup) {
  StartStep(JobPhase::kGa);
  const std::vector<Chromosome>& pending = ga_.pending();
  for (std::size_t i = 0; i < pending.size(); ++i) {
    const Candidate candidate{Decode(pending[i], spec_.decoding), pending[i].ToString(),
                              static_cast<int>(i)};
    individual_params_.push_back(FormatValues(candidate.params));
    for (const std::string& sequence : spec_.sequences) AddCandidate(candidate, sequence, lookup);
  }
  // The overfitting curve: the best so far (after the last completed generation) on the holdout.
  const int completed = static_cast<int>(ga_.history().size()) - 1;
  const int every = spec_.report.holdout_every;
  if (every > 0 && completed >= 0 && completed % every == 0) {
    const GenerationSummary best = *BestEver();
    const Candidate candidate{Decode(best.best_chromosome, spec_.decoding), best.best_chromosome.ToString(), -1};
    for (const std::string& sequence : spec_.holdout) AddCandidate(candidate, sequence, lookup);
  }
  SortQueue();
}

void Job::BuildFinalUnits(const Lookup& lookup) {
  StartStep(JobPhase::kFinal);
  std::vector<Candidate> candidates;  // first: best and stock, which carry their trajectories
  if (const std::optional<GenerationSummary> best = BestEver()) {
    candidates.push_back({Decode(best->best_chromosome, spec_.decoding),
                          best->best_chromosome.ToString(), -1, true});
  }
  candidates.push_back({LimoParams{}, "", -1, true});
  for (const Candidate& candidate : candidates) {
    for (const std::string& sequence : AllSequences()) AddCandidate(candidate, sequence, lookup);
  }
  const int points = spec_.report.sensitivity_points;
  for (std::size_t c = 0; points > 0 && c < candidates.size(); ++c) {
    for (int param = 0; param < kNumParams; ++param) {
      for (const double value : SweepValues(param, points)) {
        const Candidate swept{WithValue(candidates[c].params, param, value), "", -1};
        for (const std::string& sequence : spec_.sequences) AddCandidate(swept, sequence, lookup);
      }
    }
  }
  SortQueue();
}

Unit* Job::PopQueued() {
  while (!queue_.empty()) {
    auto it = units_.find(queue_.front());
    queue_.pop_front();
    if (it == units_.end() || it->second.final || !it->second.queued) continue;
    it->second.queued = false;
    --queued_units_;
    return &it->second;
  }
  return nullptr;
}

void Job::Requeue(Unit& unit) {
  unit.worker.clear();
  if (!unit.queued) ++queued_units_;
  unit.queued = true;
  queue_.push_front(unit.key);
}

void Job::Take(Unit& unit) {
  if (unit.queued) --queued_units_;
  unit.queued = false;  // its queue entry is skipped by PopQueued
}

void Job::Defer(Unit& unit) {
  if (!unit.queued) ++queued_units_;
  unit.queued = true;
  queue_.push_back(unit.key);
}

Unit* Job::FindUnit(const std::string& key) {
  auto it = units_.find(key);
  return it == units_.end() ? nullptr : &it->second;
}

void Job::MarkFinal(Unit& unit, StoredEvaluation evaluation) {
  if (unit.final) return;
  unit.final = true;
  if (unit.queued) --queued_units_;
  unit.queued = false;
  unit.worker.clear();
  unit.evaluation = std::move(evaluation);
  ++final_units_;
}

std::optional<double> Job::MetricOf(const StoredEvaluation& evaluation) const {
  if (evaluation.result.status != EvaluationStatus::kOk) return std::nullopt;
  return spec_.metric == wire::kMetricApeRmse ? evaluation.result.ape_rmse_m
                                              : evaluation.result.t_err_pct;
}

double Job::FitnessOf(const std::vector<std::optional<double>>& errors) const {
  return ComputeFitness(spec_.fitness, errors);
}

std::vector<double> Job::GenerationFitness() const {
  std::vector<double> fitness;
  for (const std::string& params_key : individual_params_) {
    std::vector<std::optional<double>> errors;
    for (const std::string& sequence : spec_.sequences) {
      const Unit& unit = units_.at(UnitKey(params_key, sequence));
      errors.push_back(MetricOf(*unit.evaluation));
    }
    fitness.push_back(FitnessOf(errors));
  }
  return fitness;
}


int Job::running_count() const {
  return static_cast<int>(units_.size() - final_units_) - queued_count();
}

std::optional<GenerationSummary> Job::BestEver() const {
  std::optional<GenerationSummary> best;
  for (const GenerationSummary& s : ga_.history()) {
    if (!best || s.best_fitness > best->best_fitness) best = s;
  }
  return best;
}

}  // namespace galimo
