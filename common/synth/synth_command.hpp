#pragma once
// `galimo synth` (write a generated KITTI-format sequence) and `galimo bench synth` (its speed
// and memory). Registered in coordinator/cli/main.cpp.

namespace CLI {
class App;
}

namespace galimo::cli {

void AddSynthCommand(CLI::App& app, int& exit_code);
void AddSynthBench(CLI::App& bench, int& exit_code);

}  // namespace galimo::cli
