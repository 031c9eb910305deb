// The outputs of a finished study: aggregates.csv, the seed's Figs. 8–13,
// report.md (each of the seed's findings, confirmed or not, with numbers) and
// the JSON summary.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "study/study_stats.hpp"

namespace terraloc::cli {

/// Writes aggregates.csv, fig*.png and report.md into `dir`; returns the
/// summary (grid, sensors, power_law, findings) as JSON.
nlohmann::json write_study_report(const std::string& dir, const StudyPlan& plan, const std::vector<RunRecord>& runs,
                                  const std::string& map_name, double elapsed_s);

}  // namespace terraloc::cli
