// Files of a study directory: study.json (the plan), runs.csv (one row per
// finished Monte Carlo run, appended as runs finish, so a study resumes).
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "study/study_plan.hpp"
#include "study/study_stats.hpp"

namespace terraloc::cli {

/// Writes DIR/study.json describing the plan (options, points, fingerprint).
void write_study_json(const std::string& dir, const StudyPlan& plan, const std::string& map_name);
/// Reads the plan of a study directory back (for report/recommend).
StudyPlan read_study_json(const std::string& dir, std::string* map_name);
/// Header line of runs.csv.
std::string runs_csv_header();
std::string runs_csv_row(const StudyPlan& plan, const RunRecord& r);
/// Parses DIR/runs.csv; rows naming an unknown point are an error.
std::vector<RunRecord> read_runs_csv(const std::string& dir, const StudyPlan& plan);

}  // namespace terraloc::cli
