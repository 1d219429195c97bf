// seedsim::budget — the files of a budget report: budget.csv (every row, units
// in the header), summary.json (per setting and mode: U, ν_eff, k, the
// dominant term, the averaging time meeting the specification), report.md
// with a stacked-contribution chart per setting (contrib_seed<T>_<mode>.svg,
// one panel per setting) and a map of the expanded uncertainty over (f, A)
// (expanded_seed<T>_<mode>.svg), drawn with libsim/plot.
//
// Thread-safety: writes only into `dir`; no shared state.
#pragma once

#include <string>

#include "budget/budget.h"

namespace seedsim::budget {

struct ReportOptions {
  std::string scene_label;   // the scene as the user named it (report text)
  std::string command;       // the command line that made the report (report text); empty: none
};

// Writes the files into dir (which must exist). Throws
// std::filesystem::filesystem_error when a file cannot be written.
void WriteBudgetOutputs(const BudgetPlan& plan, const BudgetResult& result, const std::string& dir,
                        const ReportOptions& options = {});

}  // namespace seedsim::budget
