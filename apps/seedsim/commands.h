// Subcommands of the `seedsim` program. Each Add*Command registers one CLI11
// subcommand whose callback does the work and sets the process exit code via
// seedsim::app::SetExitCode (see exit_codes.h). Rules for every subcommand:
//  - with --json, standard output carries exactly one JSON object and nothing
//    else; logs and progress go to standard error;
//  - the human-readable result (a reading, kappa-hat, a table, a final
//    summary) goes to ResultStream(json) (output.h): stdout without --json;
//  - errors are thrown; main prints each as one line
//    "seedsim <command>: error: ..." (output.h PrintError); one printed by a
//    command itself has the same form;
//  - bad arguments throw seedsim::app::UsageError (exit code kUsage).
#pragma once

#include <CLI/CLI.hpp>

namespace seedsim::app {

void AddChainCommand(CLI::App& app);   // apps/seedsim/cmd_chain.cc: one chain transient
void AddForceCommand(CLI::App& app);   // apps/seedsim/cmd_force.cc: DEM / reduced force waveform
void AddRunCommand(CLI::App& app);     // apps/seedsim/cmd_run.cc: one scene through the pipeline
void AddCalibrateCommand(CLI::App& app);  // apps/seedsim/cmd_calibrate.cc: `calibrate` and `measure`
void AddBenchCommand(CLI::App& app);   // apps/seedsim/cmd_bench.cc: run time against error of a reading
void AddCacheCommand(CLI::App& app);      // apps/seedsim/cmd_cache.cc: `cache info` and `cache clear`
void AddMonteCarloCommand(CLI::App& app);  // apps/seedsim/cmd_montecarlo.cc: Monte Carlo tolerance analysis
void AddMergeCommand(CLI::App& app);       // apps/seedsim/cmd_merge.cc: merge Monte Carlo shards
void AddBudgetCommand(CLI::App& app);      // apps/seedsim/cmd_budget.cc: uncertainty budget of the measured kappa

}  // namespace seedsim::app
