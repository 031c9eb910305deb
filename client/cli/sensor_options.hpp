// Shared CLI options that pick a sensor: --sensor NAME from the catalog, or
// explicit --N/--B/--Tc/--K, plus --catalog FILE to extend the catalog.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "sensor/sensor_catalog.hpp"

namespace terraloc::cli {

struct SensorChoice {
  std::string sensor;
  std::string catalog_file;
  double N = -1, B = -1, Tc = -1, K = -1, quantum = 0;

  /// Adds the options to `cmd`.
  void add_to(CLI::App& cmd, bool with_default_sensor);
  /// Resolves the choice; throws std::runtime_error with a clear message.
  SensorProfile resolve() const;
  /// The catalog (builtin merged with --catalog), throws on a bad file.
  SensorCatalog catalog() const;
};

/// Splits a comma-separated option value, dropping empty items.
std::vector<std::string> split_list(const std::string& s);

/// Throws std::runtime_error carrying `msg` (CLI front end prints it).
[[noreturn]] void fail(const std::string& msg);

}  // namespace terraloc::cli
