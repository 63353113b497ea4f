// The `galimo` executable: one binary, one subcommand per task (cli/commands.hpp), registered here.

#include <iostream>

#include <CLI/CLI.hpp>
#include <glog/logging.h>

#include "cli/cli.hpp"
#include "cli/commands.hpp"

int main(int argc, char** argv) {
  // Ceres reports through glog. Its per-solve warnings and errors (a failed Cholesky step, a solve
  // ended after invalid steps) are outcomes the backend handles and reports itself, so only fatal
  // messages reach the terminal, and none go to log files.
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = google::GLOG_FATAL;
  google::InitGoogleLogging(argv[0]);
  CLI::App app{
      "galimo: tune LIDAR-monocular visual odometry (LIMO) with a genetic algorithm, across a "
      "cluster of workers.\nExit codes: 0 ok, 1 failure, 2 usage error."};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  int exit_code = galimo::cli::kExitOk;

  // Subcommands in the order of --help: data and pipeline, the cluster, then helpers.
  galimo::cli::AddSynthCommand(app, exit_code);
  galimo::cli::AddFrontendCommand(app, exit_code);
  galimo::cli::AddEvaluateCommand(app, exit_code);
  galimo::cli::AddMetricCommand(app, exit_code);
  galimo::cli::AddCoordinatorCommand(app, exit_code);
  galimo::cli::AddWorkerCommand(app, exit_code);
  galimo::cli::AddControlCommands(app, exit_code);
  galimo::cli::AddKeygenCommand(app, exit_code);
  galimo::cli::AddReportCommand(app, exit_code);
  galimo::cli::AddDashboardCommand(app, exit_code);
  galimo::cli::AddParamsCommand(app, exit_code);

  CLI::App* bench = app.add_subcommand(
      "bench", "Benchmarks that measure the speed, memory and realism figures galimo promises");
  bench->require_subcommand(1);

  galimo::cli::AddMetricBench(*bench, exit_code);
  galimo::cli::AddSynthBench(*bench, exit_code);
  galimo::cli::AddFrontendBench(*bench, exit_code);
  galimo::cli::AddBackendBench(*bench, exit_code);
  galimo::cli::AddServiceBench(*bench, exit_code);
  galimo::cli::AddScalingBench(*bench, exit_code);
  galimo::cli::AddRealismBench(*bench, exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return galimo::cli::kExitUsage;
  }
  return exit_code;
}
