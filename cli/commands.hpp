#pragma once
// Every subcommand of the `galimo` executable, one Add<Name>Command per command and one
// Add<Name>Bench per `galimo bench` entry, each defined in cli/<name>_command.cpp or
// cli/<name>_bench.cpp and registered by cli/main.cpp (in the order of --help).

namespace CLI {
class App;
}

namespace galimo::cli {

// Data and the pipeline.
void AddSynthCommand(CLI::App& app, int& exit_code);
void AddFrontendCommand(CLI::App& app, int& exit_code);
void AddEvaluateCommand(CLI::App& app, int& exit_code);
void AddMetricCommand(CLI::App& app, int& exit_code);

// The cluster.
void AddCoordinatorCommand(CLI::App& app, int& exit_code);
void AddWorkerCommand(CLI::App& app, int& exit_code);
void AddControlCommands(CLI::App& app, int& exit_code);  // submit status results cancel resume workers
void AddKeygenCommand(CLI::App& app, int& exit_code);

// Seeing the tuning.
void AddReportCommand(CLI::App& app, int& exit_code);
void AddDashboardCommand(CLI::App& app, int& exit_code);

// Helpers.
void AddParamsCommand(CLI::App& app, int& exit_code);

// Benchmarks (sub-subcommands of `galimo bench`).
void AddMetricBench(CLI::App& bench, int& exit_code);
void AddSynthBench(CLI::App& bench, int& exit_code);
void AddFrontendBench(CLI::App& bench, int& exit_code);
void AddBackendBench(CLI::App& bench, int& exit_code);
void AddServiceBench(CLI::App& bench, int& exit_code);
void AddScalingBench(CLI::App& bench, int& exit_code);  // length, coordinator, cluster
void AddRealismBench(CLI::App& bench, int& exit_code);

}  // namespace galimo::cli
