#pragma once
// `galimo evaluate` (the LIMO pipeline with given parameters on KITTI-format sequences, scored)
// and `galimo bench backend` (backend speed, evaluation time, memory, projected GA wall time).

namespace CLI {
class App;
}

namespace galimo::cli {

void AddEvaluateCommand(CLI::App& app, int& exit_code);
void AddBackendBench(CLI::App& bench, int& exit_code);

}  // namespace galimo::cli
