#pragma once
// The subcommands of the distributed evaluation service (coordinator/cli/*, worker/cli/*).

namespace CLI {
class App;
}

namespace galimo::cli {

void AddCoordinatorCommand(CLI::App& app, int& exit_code);
void AddWorkerCommand(CLI::App& app, int& exit_code);
void AddControlCommands(CLI::App& app, int& exit_code);  // submit status results cancel resume workers
void AddServiceBench(CLI::App& bench, int& exit_code);

}  // namespace galimo::cli
