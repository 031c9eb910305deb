// Named sensor profiles (the seed's Table 3 and examples), loaded from a JSON
// catalog that users can extend. The default catalog is compiled in.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "sensor/gyro_noise.hpp"

namespace terraloc {

struct SensorProfile {
  std::string name;
  std::string grade;                 ///< tactical / industrial / MEMS / example
  GyroNoiseParams gyro;              ///< B is the Gauss–Markov stationary std
  std::optional<double> price_usd;   ///< unknown when absent
  std::string source;                ///< where the numbers come from
  std::vector<std::string> assumed;  ///< fields not given by the source
};

class SensorCatalog {
 public:
  /// The catalog compiled into the binary (common/data/sensors.json).
  static const SensorCatalog& builtin();
  /// Parses a catalog document; errors name the entry and field.
  static Result<SensorCatalog> parse(std::string_view json_text, std::string_view origin);
  /// Reads a catalog from a regular file of at most kMaxCatalogBytes.
  static Result<SensorCatalog> load_file(const std::string& path);
  /// A catalog of a thousand sensors is ~300 kB; the JSON tree takes ~10×.
  static constexpr std::size_t kMaxCatalogBytes = std::size_t{16} << 20;

  /// Adds or replaces (by case-insensitive name) every profile of `other`.
  void merge(const SensorCatalog& other);
  /// Case-insensitive lookup; ignores spaces, '-' and '_' ("Landmark 30").
  const SensorProfile* find(std::string_view name) const;
  const std::vector<SensorProfile>& profiles() const { return profiles_; }
  /// Comma-separated names, for error messages and --help.
  std::string names() const;

 private:
  void merge_one(SensorProfile p);
  std::vector<SensorProfile> profiles_;
};

}  // namespace terraloc
