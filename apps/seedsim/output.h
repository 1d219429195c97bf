// What every subcommand shares about its output: progress on standard error
// (silenced by the global --quiet flag) and the version keys of JSON outputs.
#pragma once

#include <nlohmann/json.hpp>

#include "progress/progress.h"

namespace seedsim::app {

// The global --quiet flag (set by main before any subcommand runs).
void SetQuiet(bool quiet);
bool Quiet();

// Progress for a long command: an empty callback with --quiet, else a
// progress::TextRenderer on standard error (a bar with rate and ETA on a
// terminal, a plain line every few seconds otherwise). All callbacks returned
// share one renderer. Standard output is never touched, so --json stays clean.
progress::Callback CliProgress();

// Adds "seedsim_version" and "ngspice_version" (the libngspice loaded at run
// time) to a JSON summary.
void AddVersionKeys(nlohmann::json& j);
void AddVersionKeys(nlohmann::ordered_json& j);

}  // namespace seedsim::app
