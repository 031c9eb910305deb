// The `--json` output of the tracking commands: the header object plus
// `runs[]`, one entry per sensor profile.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace terraloc::cli {

/// Prints `j` with j["runs"] = [to_json(name, result) for each result].
template <typename Result, typename ToJson>
void print_json_runs(nlohmann::json j, const std::vector<std::pair<std::string, Result>>& results, ToJson to_json) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& [name, r] : results) runs.push_back(to_json(name, r));
  j["runs"] = runs;
  std::puts(j.dump(2).c_str());
}

}  // namespace terraloc::cli
