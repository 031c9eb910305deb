// Where tests find the real drives of ../shared/data (the LTI test track, the
// I-376 passes): public data that stays out of the project. A test that
// needs it skips, saying so, where it is absent.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "map/survey_import.hpp"

namespace terraloc::test_data {

using terraloc::Result;
using terraloc::SurveyImport;

/// The shared data folder: $TERRALOC_SHARED_DATA, else ../shared/data beside
/// the checkout.
inline std::string shared_data_dir() {
  if (const char* e = std::getenv("TERRALOC_SHARED_DATA"); e != nullptr && *e != '\0') return e;
  return std::string(TERRALOC_SOURCE_DIR) + "/../shared/data";
}

/// The named data set's folder with a trailing '/', or "" when it is absent.
inline std::string shared_data(const std::string& name) {
  const std::string dir = shared_data_dir() + "/" + name;
  std::error_code ec;
  return std::filesystem::is_directory(dir, ec) ? dir + "/" : std::string();
}

/// A map from I-376 passes (`names` without ".csv", `rtk_fixed` rows),
/// merged when `merge`; the caller has checked that `dir` exists.
inline Result<SurveyImport> import_i376(const std::string& dir, const std::vector<std::string>& names,
                                        bool merge = false) {
  SurveyOptions so;
  so.columns.quality = "rtk_fixed";
  so.merge_passes = merge;
  std::vector<std::string> paths;
  for (const auto& n : names) paths.push_back(dir + n + ".csv");
  return import_surveys(paths, so);
}

}  // namespace terraloc::test_data

/// Skips the current test with a clear message when `dir` (from shared_data) is empty.
#define TERRALOC_REQUIRE_SHARED_DATA(dir, name)                                                      \
  if ((dir).empty())                                                                                 \
  GTEST_SKIP() << "shared data '" << (name) << "' not found under " << terraloc::test_data::shared_data_dir() \
               << " (set TERRALOC_SHARED_DATA); this test reads the real drives there"
