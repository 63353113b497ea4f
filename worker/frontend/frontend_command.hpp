#pragma once
// `galimo frontend` (build or load the frontend cache of a sequence and print its statistics) and
// `galimo bench frontend` (frontend speed per core, cache load time, peak memory).

namespace CLI {
class App;
}

namespace galimo::cli {

void AddFrontendCommand(CLI::App& app, int& exit_code);
void AddFrontendBench(CLI::App& bench, int& exit_code);

}  // namespace galimo::cli
