#pragma once
// Helpers of the service tests: child processes, control calls, the reference run.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/control_client.hpp"
#include "tests/common/test_process.hpp"
#include "coordinator/ga/ga_engine.hpp"
#include "coordinator/service/fitness.hpp"
#include "coordinator/service/job_spec.hpp"
#include "worker/service/analytic_evaluator.hpp"

namespace galimo::testing {

using nlohmann::json;

// A TCP listener on 127.0.0.1 that never accepts: a peer that connects to it is never answered
// (the kernel completes the handshake, nobody speaks ZMTP). Closed with the object.
class SilentListener {
 public:
  SilentListener() : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address);
    ::listen(fd_, 16);
    socklen_t length = sizeof address;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    endpoint_ = "tcp://127.0.0.1:" + std::to_string(ntohs(address.sin_port));
  }
  ~SilentListener() { ::close(fd_); }
  SilentListener(const SilentListener&) = delete;
  SilentListener& operator=(const SilentListener&) = delete;
  const std::string& endpoint() const { return endpoint_; }

 private:
  int fd_;
  std::string endpoint_;
};

// A control request; json of the reply document (or {"errors": [...]} when refused / unanswered).
// `target`: an endpoint, or a cli::ResolvedControl with keys.
template <class Target>
json Control(const Target& target, const wire::ControlRequest& request, zmq::context_t* context = nullptr) {
  StatusOr<wire::ControlReply> reply = cli::CallCoordinator(target, request, 3000, context);
  if (!reply.ok()) return {{"errors", {reply.message()}}};
  if (!reply->ok()) return {{"errors", std::vector<std::string>(reply->errors().begin(), reply->errors().end())}};
  if (!reply->job_id().empty() && reply->json().empty()) return {{"job", reply->job_id()}};
  return json::parse(reply->json());
}

template <class Target>
json Status(const Target& target, const std::string& job, zmq::context_t* context = nullptr) {
  wire::ControlRequest request;
  request.mutable_status()->set_job_id(job);
  return Control(target, request, context);
}

template <class Target>
json Results(const Target& target, const std::string& job, zmq::context_t* context = nullptr) {
  wire::ControlRequest request;
  request.mutable_results()->set_job_id(job);
  return Control(target, request, context);
}

template <class Target>
std::string Submit(const Target& target, const std::string& yaml, zmq::context_t* context = nullptr) {
  wire::ControlRequest request;
  request.mutable_submit()->set_yaml(yaml);
  request.mutable_submit()->set_source("test");
  const json reply = Control(target, request, context);
  return reply.contains("job") ? reply["job"].get<std::string>() : "";
}

template <class Target>
json Workers(const Target& target, zmq::context_t* context = nullptr) {
  wire::ControlRequest request;
  request.mutable_workers();
  return Control(target, request, context);
}

inline bool IsFinished(const json& status) {
  return status.contains("state") && (status["state"] == "done" || status["state"] == "failed" ||
                                      status["state"] == "cancelled");
}

// The job every cluster test runs: population 12 x 5 generations on two sequences (+ holdout).
inline std::string TestJobYaml(int generations = 5, const std::string& name = "cluster") {
  return "name: " + name + "\ndataset: kitti\nsequences: ['04', '01']\nholdout: ['00']\n"
         "metric: kitti_t_err\nfitness: inverse_mean_error\n"
         "ga:\n  population: 12\n  generations: " + std::to_string(generations) +
         "\n  seed: 11\n  elitism: 1\n  seeds: [stock]\n"
         "evaluation:\n  task_timeout_s: 20\n  max_attempts: 5\n";
}

inline const char* kTestDataset = "kitti=virtual:04=271,01=1101,00=4541";

struct ReferenceRun {
  std::vector<GenerationSummary> history;
  std::size_t distinct_evaluations = 0;  // (params, sequence) pairs incl. final best / stock, and
                                          // the final ones run again for their trajectories
};

// One sequence's value of the job's metric for a parameter set (nullopt: a failed evaluation).
using ErrorOf = std::function<std::optional<double>(const LimoParams& params, const std::string& sequence)>;

inline std::optional<double> AnalyticError(const LimoParams& params, const std::string& sequence) {
  return AnalyticErrors(params, sequence).t_err_pct;
}

// The same job run in-process: the GA with the given fitness (the analytic one by default), no
// service in between.
inline ReferenceRun InProcessRun(const std::string& yaml, const ErrorOf& error_of = AnalyticError) {
  const JobSpec spec = *ParseJobSpec(yaml).spec;
  GaEngine ga(spec.ga);
  std::set<std::string> evaluated;
  std::map<std::string, std::optional<double>> memo;
  auto error = [&](const LimoParams& params, const std::string& sequence) {
    const std::string key = FormatValues(params) + "|" + sequence;
    evaluated.insert(key);
    auto known = memo.find(key);
    if (known == memo.end()) known = memo.emplace(key, error_of(params, sequence)).first;
    return known->second;
  };
  while (!ga.done()) {
    std::vector<double> fitness;
    for (const Chromosome& c : ga.pending()) {
      std::vector<std::optional<double>> errors;
      for (const std::string& s : spec.sequences) errors.push_back(error(Decode(c, spec.decoding), s));
      fitness.push_back(ComputeFitness(spec.fitness, errors));
    }
    ga.Tell(fitness);
  }
  GenerationSummary best = ga.history().front();
  for (const GenerationSummary& s : ga.history()) {
    if (s.best_fitness > best.best_fitness) best = s;
  }
  std::vector<std::string> all = spec.sequences;
  all.insert(all.end(), spec.holdout.begin(), spec.holdout.end());
  // The final evaluations of best and stock record their trajectories: those already evaluated
  // during the GA (without them) run once more.
  const std::set<std::string> before_final = evaluated;
  std::set<std::string> again;
  for (const std::string& s : all) {
    for (const LimoParams& params : {Decode(best.best_chromosome, spec.decoding), LimoParams{}}) {
      const std::string key = FormatValues(params) + "|" + s;
      if (before_final.count(key)) again.insert(key);
      error(params, s);
    }
  }
  return {ga.history(), evaluated.size() + again.size()};
}

inline json HistoryJson(const std::vector<GenerationSummary>& history) {
  json out = json::array();
  for (const GenerationSummary& s : history) {
    out.push_back({{"generation", s.generation},
                   {"best_fitness", s.best_fitness},
                   {"mean_fitness", s.mean_fitness},
                   {"best_chromosome", s.best_chromosome.ToString()}});
  }
  return out;
}

}  // namespace galimo::testing
